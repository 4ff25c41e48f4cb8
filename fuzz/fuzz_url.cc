// Request targets: the path and query of every HTTP request and WebSocket upgrade.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "http/url.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view target(reinterpret_cast<const char*>(data), size);
  if (auto t = cranio::server::parse_target(target)) {
    // A parsed path never holds a NUL (it would cut a file name short).
    if (t->path.find('\0') != std::string::npos) __builtin_trap();
  }
  (void)cranio::server::percent_decode(target, true);
  return 0;
}
