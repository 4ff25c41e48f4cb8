// A fresh temporary folder per test, removed afterwards.
#pragma once

#include <filesystem>
#include <string>

#include "util/hash.h"

namespace cranio::testing {

class TempDir {
 public:
  TempDir() : path_(std::filesystem::temp_directory_path() / ("cranio-test-" + random_hex(8))) {
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace cranio::testing
