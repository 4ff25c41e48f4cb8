// Session recordings (.crec) as the replay and the training tools read them.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include "recording/recording.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                            ("cranio-fuzz-" + std::to_string(getpid()) + ".crec");
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    cranio::recording::read(file);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
