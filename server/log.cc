#include "log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

#include "util/clock.h"

namespace cranio::log {
namespace {

std::atomic<int> g_min_level{static_cast<int>(Level::kInfo)};
std::mutex g_mutex;

const char* name_of(Level level) {
  switch (level) {
    case Level::kDebug:
      return "debug";
    case Level::kInfo:
      return "info";
    case Level::kWarn:
      return "warn";
    case Level::kError:
      return "error";
  }
  return "info";
}

}  // namespace

void set_min_level(Level level) {
  g_min_level = static_cast<int>(level);
}

bool parse_level(std::string_view name, Level* out) {
  for (Level l : {Level::kDebug, Level::kInfo, Level::kWarn, Level::kError})
    if (name == name_of(l)) {
      *out = l;
      return true;
    }
  return false;
}

void write(Level level, std::string_view event, nlohmann::json fields) {
  if (static_cast<int>(level) < g_min_level.load(std::memory_order_relaxed)) return;
  nlohmann::json line = {{"ts", utc_now_iso8601()}, {"level", name_of(level)}, {"event", event}};
  if (fields.is_object()) line.update(fields);
  // Replace invalid UTF-8 (e.g. a raw request path) instead of throwing.
  const std::string text = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::lock_guard lock(g_mutex);
  std::fprintf(stderr, "%s\n", text.c_str());
  std::fflush(stderr);
}

}  // namespace cranio::log
