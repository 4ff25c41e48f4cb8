cmake_minimum_required(VERSION 3.25)
project(Cranio VERSION 0.1.0 DESCRIPTION "Robotic craniotomy workstation" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # core is linked into plugin .so files too
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CRANIO_BUILD_TESTS "Build the test suites" ON)
option(CRANIO_BUILD_BENCH "Build the benchmarks" ON)
set(CRANIO_SHARED_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "The project's shared real data (CT, meshes, point clouds) used by tests")
set(CRANIO_MODEL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models" CACHE PATH
    "Where the shipped perception models are (the plugins' default model files)")
option(CRANIO_WERROR "Treat warnings as errors" OFF)
# For simulation campaigns only (cranio-experiment, cranio-sim): 1.75x faster, the same outcome
# in 300 of 300 trials (docs/BENCHMARKS.md). NOT for craniod or anything that links PCL: Debian's
# PCL is built for generic x86-64, and Eigen objects crossing into it with AVX alignment crash
# (registration tests segfault), and the dexel fast path stops matching its reference bit for bit.
option(CRANIO_NATIVE_ARCH "Compile for the build machine's CPU (-march=native)" OFF)
if(CRANIO_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native CRANIO_HAS_MARCH_NATIVE)
  if(CRANIO_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
  endif()
endif()

set(CRANIO_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Wunused -Woverloaded-virtual -Wformat=2)
if(CRANIO_WERROR)
  list(APPEND CRANIO_WARNINGS -Werror)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(CranioPlugin)
include(CranioPrecompile)

find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PostgreSQL REQUIRED)  # libpq: the fleet store (docs/deployment.md)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(assimp 5 REQUIRED)
find_package(urdfdom REQUIRED)
find_package(PkgConfig REQUIRED)
# (libzip's CMake package wants its command-line tools installed too; pkg-config does not.)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(FFTW REQUIRED IMPORTED_TARGET fftw3)
find_package(VTK 9 REQUIRED COMPONENTS IOImage FiltersCore CommonDataModel)
# DICOM series: GDCM (slice sorting, rescale, orientation; VTK's reader flips rows and drops
# the orientation).
find_package(GDCM 3 REQUIRED)
# Registration: PCL (features, RANSAC, ICP) and OpenCV's hand-eye solvers, in their own
# library so only registration code sees their headers.
find_package(PCL 1.13 REQUIRED COMPONENTS common io features filters kdtree search registration)
# Debian's per-module OpenCV packages ship no CMake config (only libopencv-dev, which pulls
# every module, does): find the two libraries directly.
find_path(OPENCV_INCLUDE_DIR opencv2/calib3d.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE_LIBRARY opencv_core REQUIRED)
find_library(OPENCV_CALIB3D_LIBRARY opencv_calib3d REQUIRED)
find_package(Torch REQUIRED)  # libtorch-dev: training only (cranio-train, its tests)
# The thickness map's ray queries need exact predicates (GMP behind CGAL's Epick kernel).
find_package(CGAL 5 REQUIRED)
# Navigation (3D Slicer): OpenIGTLink's messages and their CRC-64. Debian's config file defines
# no target, so one is made here.
find_path(OPENIGTLINK_INCLUDE_DIR igtlTransformMessage.h PATH_SUFFIXES openigtlink REQUIRED)
find_library(OPENIGTLINK_LIBRARY OpenIGTLink REQUIRED)
add_library(cranio::openigtlink INTERFACE IMPORTED)
set_target_properties(cranio::openigtlink PROPERTIES
  INTERFACE_INCLUDE_DIRECTORIES ${OPENIGTLINK_INCLUDE_DIR}
  INTERFACE_LINK_LIBRARIES ${OPENIGTLINK_LIBRARY})

# The cell description (the robot's URDF, with its licence) where craniod finds it: in the
# build tree, and installed as share/cranio/cell next to bin/.
set(CRANIO_BUILD_CELL_DIR ${CMAKE_BINARY_DIR}/share/cranio/cell)
file(COPY ${CRANIO_SHARED_DATA}/robot/iiwa14.urdf
          ${CRANIO_SHARED_DATA}/robot/LICENSE-lbr_fri_ros2_stack
     DESTINATION ${CRANIO_BUILD_CELL_DIR})
install(FILES ${CRANIO_BUILD_CELL_DIR}/iiwa14.urdf ${CRANIO_BUILD_CELL_DIR}/LICENSE-lbr_fri_ros2_stack
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cranio/cell)

# The shipped perception models (the plugins find them at ../../../share/cranio/models), the
# browser UI when `./cranio setup` has built it, and the service unit and config to adapt
# (docs/deployment.md).
install(FILES models/cma-craniotomy.cpm models/cma-fused.cpm models/force-threshold.cpm
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cranio/models)
install(DIRECTORY web-static/dist/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cranio/web OPTIONAL)
install(FILES examples/systemd/craniod.service examples/systemd/craniod.json
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cranio/systemd)

# Where built plugins land, so craniod and the contract tests find them in one folder.
set(CRANIO_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/plugins)
file(MAKE_DIRECTORY ${CRANIO_PLUGIN_OUTPUT_DIR})

add_subdirectory(api)
add_subdirectory(core)
add_subdirectory(plugins)
add_subdirectory(server)
add_subdirectory(tools)

if(CRANIO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CRANIO_BUILD_BENCH)
  add_subdirectory(bench)
endif()
