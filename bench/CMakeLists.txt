find_package(benchmark REQUIRED)
add_executable(foundation_bench foundation_bench.cc)
target_link_libraries(foundation_bench PRIVATE cranio_server benchmark::benchmark)
target_compile_options(foundation_bench PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(foundation_bench PRIVATE
  CRANIO_FIXTURE_DIR="${CMAKE_BINARY_DIR}/tests/contract/fixtures")
if(TARGET good)
  add_dependencies(foundation_bench good)
endif()
