// Structured log lines: one JSON object per line on stderr, with ts, level and event.
// Thread-safe; takes a mutex, so never call it from the control thread.
#pragma once

#include <nlohmann/json.hpp>
#include <string_view>

namespace cranio::log {

enum class Level { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

void set_min_level(Level level);
bool parse_level(std::string_view name, Level* out);
void write(Level level, std::string_view event, nlohmann::json fields = nlohmann::json::object());

inline void debug(std::string_view e, nlohmann::json f = nlohmann::json::object()) {
  write(Level::kDebug, e, std::move(f));
}
inline void info(std::string_view e, nlohmann::json f = nlohmann::json::object()) {
  write(Level::kInfo, e, std::move(f));
}
inline void warn(std::string_view e, nlohmann::json f = nlohmann::json::object()) {
  write(Level::kWarn, e, std::move(f));
}
inline void error(std::string_view e, nlohmann::json f = nlohmann::json::object()) {
  write(Level::kError, e, std::move(f));
}

}  // namespace cranio::log
