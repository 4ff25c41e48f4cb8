# The FRI client against fixed bytes and against a UDP robot emulator on loopback.
add_executable(fri_tests fri_emulator.cc fri_test.cc)
target_link_libraries(fri_tests PRIVATE cranio_fri GTest::gtest_main)
target_compile_options(fri_tests PRIVATE ${CRANIO_WARNINGS})
gtest_discover_tests(fri_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)
