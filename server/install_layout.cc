#include "install_layout.h"

namespace cranio::server {

std::filesystem::path executable_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

namespace {

// Empty when the executable's folder is unknown: never a path relative to the working folder
// (a plugin folder is loaded as code).
std::filesystem::path beside_executable(const std::filesystem::path& relative) {
  const auto dir = executable_dir();
  return dir.empty() ? dir : (dir / relative).lexically_normal();
}

}  // namespace

std::filesystem::path installed_plugin_dir() {
  return beside_executable("../lib/cranio/plugins");
}
std::filesystem::path installed_web_root() {
  return beside_executable("../share/cranio/web");
}
std::filesystem::path installed_cell_dir() {
  return beside_executable("../share/cranio/cell");
}

}  // namespace cranio::server
