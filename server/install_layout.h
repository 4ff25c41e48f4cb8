// Where an installed craniod finds what `cmake --install` laid out next to it:
//   <prefix>/bin/craniod
//   <prefix>/lib/cranio/plugins/*.so      (the default --plugin-dir)
//   <prefix>/share/cranio/web/            (the default --web-root, when the UI was built)
//   <prefix>/share/cranio/cell/           (the robot description)
//   <prefix>/share/cranio/models/         (the shipped perception models; see the plugins)
#pragma once

#include <filesystem>

namespace cranio::server {

// The folder of the running executable; empty if /proc/self/exe cannot be read.
std::filesystem::path executable_dir();
// Each may not exist (a build tree), and is empty when the executable's folder is unknown.
std::filesystem::path installed_plugin_dir();
std::filesystem::path installed_web_root();
std::filesystem::path installed_cell_dir();

}  // namespace cranio::server
