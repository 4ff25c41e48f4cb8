# Contract fixtures: one .so per rule of the ABI that the host must enforce.
set(FIXTURE_DIR ${CMAKE_CURRENT_BINARY_DIR}/fixtures)
file(MAKE_DIRECTORY ${FIXTURE_DIR})

function(cranio_fixture name)
  cranio_add_plugin(${name} SOURCES fixtures/fixture_plugin.c OUTPUT_DIRECTORY ${FIXTURE_DIR})
  target_compile_definitions(${name} PRIVATE ${ARGN})
  list(APPEND CRANIO_FIXTURES ${name})
  set(CRANIO_FIXTURES ${CRANIO_FIXTURES} PARENT_SCOPE)
endfunction()

cranio_fixture(good)
cranio_fixture(wrong_major FIXTURE_NAME="fixture-wrong-major" FIXTURE_ABI_MAJOR=2)
cranio_fixture(newer_minor FIXTURE_NAME="fixture-newer-minor" FIXTURE_ABI_MINOR=99)
cranio_fixture(no_entry FIXTURE_NAME="fixture-no-entry" FIXTURE_NO_ENTRY)
cranio_fixture(null_descriptor FIXTURE_NULL_DESCRIPTOR)
cranio_fixture(short_descriptor FIXTURE_NAME="fixture-short" FIXTURE_STRUCT_SIZE=24)
cranio_fixture(unknown_kind FIXTURE_NAME="fixture-unknown-kind" FIXTURE_KIND=77)
cranio_fixture(init_fails FIXTURE_NAME="fixture-init-fails" FIXTURE_INIT_FAILS)
# Same name as `good`: loads second (name order), so it is the one refused.
cranio_fixture(zz_duplicate_name)
set(CRANIO_FIXTURES ${CRANIO_FIXTURES} PARENT_SCOPE)
# Scripted hardware for the control-loop monitors, in a folder of its own (the fixture folder
# is loaded whole by the host tests).
set(FAKE_DIR ${CMAKE_CURRENT_BINARY_DIR}/fake)
cranio_add_plugin(fake_hardware SOURCES fixtures/fake_hardware.cc OUTPUT_DIRECTORY ${FAKE_DIR})
cranio_add_plugin(wild_executor SOURCES fixtures/wild_executor.cc OUTPUT_DIRECTORY ${FAKE_DIR})
cranio_add_plugin(locked_perception SOURCES fixtures/locked_perception.cc OUTPUT_DIRECTORY ${FAKE_DIR})
# Not a shared object at all.
file(WRITE ${FIXTURE_DIR}/not_elf.so "this is not an ELF file\n")

add_executable(contract_tests control_loop_test.cc fault_injection_test.cc host_refusals_test.cc
  plugin_contract_test.cc sim_plugin_test.cc)
target_link_libraries(contract_tests PRIVATE cranio_server GTest::gtest_main)
cranio_precompile(contract_tests GTEST)
target_compile_options(contract_tests PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(contract_tests PRIVATE
  CRANIO_FIXTURE_DIR="${FIXTURE_DIR}"
  CRANIO_FAKE_DIR="${FAKE_DIR}"
  CRANIO_PLUGIN_DIR="${CRANIO_PLUGIN_OUTPUT_DIR}")
add_dependencies(contract_tests fake_hardware wild_executor locked_perception hardware_sim planner_spiral perception_cma perception_threshold
  executor_projection executor_stop executor_open_loop ${CRANIO_FIXTURES})
gtest_discover_tests(contract_tests DISCOVERY_TIMEOUT 30)

# Its own executable: it replaces malloc to count allocations in the control-cycle step.
add_executable(perception_plugin_tests perception_plugin_test.cc)
target_link_libraries(perception_plugin_tests PRIVATE cranio_server GTest::gtest_main)
target_compile_options(perception_plugin_tests PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(perception_plugin_tests PRIVATE
  CRANIO_PLUGIN_DIR="${CRANIO_PLUGIN_OUTPUT_DIR}" CRANIO_MODEL_DIR="${CRANIO_MODEL_DIR}")
add_dependencies(perception_plugin_tests perception_cma perception_threshold)
gtest_discover_tests(perception_plugin_tests DISCOVERY_TIMEOUT 30)

# A plugin built out of tree against the installed package: proves find_package(Cranio).
add_test(NAME out_of_tree_plugin
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree_plugin.sh
          ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}/examples/plugin-template
          $<TARGET_FILE:cranio-plugins> $<TARGET_FILE:contract_tests>)
set_tests_properties(out_of_tree_plugin PROPERTIES TIMEOUT 300)
