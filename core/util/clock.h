// Wall-clock helpers for timestamps that are stored or logged (never for control timing).
#pragma once

#include <cstdint>
#include <string>

namespace cranio {

// UTC, ISO 8601 with milliseconds, e.g. "2026-12-13T02:27:04.123Z".
std::string utc_now_iso8601();
// The same form for a time given in milliseconds since the Unix epoch.
std::string utc_iso8601(int64_t unix_ms);

// Milliseconds since the Unix epoch.
int64_t unix_time_ms();

}  // namespace cranio
