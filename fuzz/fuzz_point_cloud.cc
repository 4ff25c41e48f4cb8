// Depth-camera clouds (PCD or PLY, sniffed) as POST /registrations reads them from a blob.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string_view>

#include "registration/point_cloud.h"
#include "util/coded_error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path scratch = [] {
    auto p =
        std::filesystem::temp_directory_path() / ("cranio-fuzz-cloud-" + std::to_string(getpid()));
    std::filesystem::create_directories(p);
    return p;
  }();
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    cranio::registration::read_cloud(bytes, cranio::registration::CloudUnit::kMillimetre, scratch);
  } catch (const cranio::CodedError&) {
  } catch (const std::runtime_error&) {
  }
  return 0;
}
