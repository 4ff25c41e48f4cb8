# libFuzzer harnesses, one per parser that reads bytes from outside the process. A project of
# its own, built with clang (bench/fuzz.sh): the main build stays g++. Each harness compiles
# only the sources of its parser, with ASan + UBSan and libFuzzer's coverage.
cmake_minimum_required(VERSION 3.25)
project(cranio_fuzz C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzzers need clang (libFuzzer): CXX=clang++-14 (bench/fuzz.sh does this)")
endif()
set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
set(SAN -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(-O1 -g ${SAN} -Wall -Wextra)
add_link_options(${SAN})

find_package(nlohmann_json 3.10 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenSSL REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(assimp 5 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(VTK 9 REQUIRED COMPONENTS IOImage FiltersCore CommonDataModel)
find_package(GDCM 3 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
find_package(Protobuf 3.21 REQUIRED)

function(cranio_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${name}.cc ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${ROOT}/core ${ROOT}/server ${ROOT}/api
                                             ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json Eigen3::Eigen ${F_LIBS})
endfunction()

cranio_fuzzer(fuzz_model_import
  SOURCES ${ROOT}/core/geometry/model_import.cc ${ROOT}/core/geometry/mesh_io.cc
          ${ROOT}/core/geometry/ct_import.cc ${ROOT}/core/geometry/triangle_mesh.cc
          ${ROOT}/core/geometry/dicom_series.cc ${ROOT}/core/geometry/ply_header.cc
          ${ROOT}/core/util/hash.cc
  LIBS assimp::assimp PkgConfig::LIBZIP OpenSSL::Crypto ${VTK_LIBRARIES} gdcmMSFF)

cranio_fuzzer(fuzz_point_cloud
  SOURCES ${ROOT}/core/registration/point_cloud.cc ${ROOT}/core/geometry/triangle_mesh.cc
          ${ROOT}/core/geometry/ply_header.cc
  LIBS ${PCL_LIBRARIES})
target_include_directories(fuzz_point_cloud PRIVATE ${PCL_INCLUDE_DIRS})

cranio_fuzzer(fuzz_recording SOURCES ${ROOT}/core/recording/recording.cc)

protobuf_generate_cpp(FRI_SRCS FRI_HDRS ${ROOT}/plugins/hardware-fri/fri.proto)
cranio_fuzzer(fuzz_fri_codec
  SOURCES ${ROOT}/plugins/hardware-fri/fri_codec.cc ${FRI_SRCS}
  LIBS protobuf::libprotobuf)
target_include_directories(fuzz_fri_codec PRIVATE ${ROOT}/plugins/hardware-fri)

cranio_fuzzer(fuzz_url SOURCES ${ROOT}/server/http/url.cc)

cranio_fuzzer(fuzz_json_body
  SOURCES ${ROOT}/core/util/bounded_json.cc ${ROOT}/server/http/router.cc
          ${ROOT}/server/http/types.cc
  LIBS SQLite::SQLite3)
