# The FRI client against fixed bytes and against a UDP robot emulator on loopback.
# Prefixed "fri." so that `ctest -R fri` selects these suites (gtest names them Fri…).
add_executable(fri_tests fri_emulator.cc fri_test.cc fri_link_test.cc)
target_link_libraries(fri_tests PRIVATE cranio_fri GTest::gtest_main)
target_compile_options(fri_tests PRIVATE ${CRANIO_WARNINGS})
gtest_discover_tests(fri_tests TEST_PREFIX "fri." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60 RUN_SERIAL TRUE)

add_executable(fri_plugin_tests fri_emulator.cc fri_plugin_test.cc fri_plugin_safety_test.cc)
target_link_libraries(fri_plugin_tests PRIVATE cranio_server cranio_fri GTest::gtest_main)
cranio_precompile(fri_plugin_tests GTEST)
target_compile_options(fri_plugin_tests PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(fri_plugin_tests PRIVATE
  CRANIO_PLUGIN_DIR="${CRANIO_PLUGIN_OUTPUT_DIR}"
  CRANIO_DEFAULT_URDF="${CRANIO_SHARED_DATA}/robot/iiwa14.urdf")
add_dependencies(fri_plugin_tests hardware_fri executor_open_loop)
# Timing against a UDP peer: run alone, not beside the browser test.
gtest_discover_tests(fri_plugin_tests TEST_PREFIX "fri." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
