# An out-of-tree Cranio plugin. Build against an installed Cranio:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/cranio/is/installed
#   cmake --build build
#   cranio-plugins check build/mesh_stats.so
cmake_minimum_required(VERSION 3.25)
project(mesh_stats_plugin LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Cranio 0.1 REQUIRED)       # cranio::api and cranio_add_plugin()
find_package(nlohmann_json 3 REQUIRED)  # for the JSON configuration and result

cranio_add_plugin(mesh_stats SOURCES mesh_stats.cc)
target_link_libraries(mesh_stats PRIVATE nlohmann_json::nlohmann_json)
