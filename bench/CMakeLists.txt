find_package(benchmark REQUIRED)
add_executable(foundation_bench foundation_bench.cc)
target_link_libraries(foundation_bench PRIVATE cranio_server benchmark::benchmark)
target_compile_options(foundation_bench PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(foundation_bench PRIVATE
  CRANIO_FIXTURE_DIR="${CMAKE_BINARY_DIR}/tests/contract/fixtures")
if(TARGET good)
  add_dependencies(foundation_bench good)
endif()

find_package(CGAL 5 REQUIRED)
add_executable(planner_bench planner_bench.cc)
target_link_libraries(planner_bench PRIVATE cranio::core CGAL::CGAL benchmark::benchmark)
target_compile_options(planner_bench PRIVATE ${CRANIO_WARNINGS})

add_executable(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE cranio::core benchmark::benchmark)
target_compile_options(sim_bench PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(sim_bench PRIVATE
  CRANIO_DEFAULT_URDF="${CRANIO_SHARED_DATA}/robot/iiwa14.urdf")

add_executable(perception_bench perception_bench.cc)
target_link_libraries(perception_bench PRIVATE cranio::perception_train benchmark::benchmark)
target_compile_options(perception_bench PRIVATE ${CRANIO_WARNINGS})

add_executable(control_loop_bench control_loop_bench.cc)
target_link_libraries(control_loop_bench PRIVATE cranio_server benchmark::benchmark)
target_compile_options(control_loop_bench PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(control_loop_bench PRIVATE CRANIO_PLUGIN_DIR="${CRANIO_PLUGIN_OUTPUT_DIR}")

add_executable(registration_bench registration_bench.cc)
target_link_libraries(registration_bench PRIVATE cranio::registration benchmark::benchmark)
target_compile_options(registration_bench PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(registration_bench PRIVATE CRANIO_SHARED_DATA="${CRANIO_SHARED_DATA}")
