#include "install_layout.h"

namespace cranio::server {

std::filesystem::path executable_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

std::filesystem::path installed_plugin_dir() {
  return (executable_dir() / ".." / "lib" / "cranio" / "plugins").lexically_normal();
}

std::filesystem::path installed_web_root() {
  return (executable_dir() / ".." / "share" / "cranio" / "web").lexically_normal();
}

std::filesystem::path installed_cell_dir() {
  return (executable_dir() / ".." / "share" / "cranio" / "cell").lexically_normal();
}

}  // namespace cranio::server
