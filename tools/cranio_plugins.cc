// cranio-plugins check <file.so | folder>...: loads plugins exactly as craniod does and
// prints what loaded and what was refused (JSON). Exit 0 if all loaded, 1 if any was refused,
// 2 on bad usage. For plugin authors and for CI.
#include <filesystem>
#include <iostream>

#include "log.h"
#include "plugin_host/plugin_host.h"

int main(int argc, char** argv) {
  const std::string usage =
      "usage: cranio-plugins check <plugin.so | folder>...\n"
      "Loads each plugin as craniod would and prints the result as JSON.\n";
  if (argc < 3 || std::string(argv[1]) != "check") {
    if (argc >= 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
      std::cout << usage;
      return 0;
    }
    std::cerr << "cranio-plugins: error: expected 'check' and at least one path\n" << usage;
    return 2;
  }
  cranio::log::set_min_level(cranio::log::Level::kWarn);
  cranio::plugins::PluginHost host(std::filesystem::temp_directory_path());
  for (int i = 2; i < argc; ++i) {
    const std::filesystem::path p = argv[i];
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec))
      host.load_folder(p);
    else if (std::filesystem::exists(p, ec))
      host.load_file(std::filesystem::absolute(p));
    else {
      std::cerr << "cranio-plugins: error: no such file or folder: " << p << "\n";
      return 2;
    }
  }
  std::cout << host.to_json().dump(2) << "\n";
  return host.refused().empty() ? 0 : 1;
}
