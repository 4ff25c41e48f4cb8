find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(unit)
add_subdirectory(contract)
add_subdirectory(integration)
add_subdirectory(perception)
add_subdirectory(fri)
add_subdirectory(ui)

# Every parser fuzzed briefly (bench/fuzz.sh: clang-14, ASan + UBSan; the fixed crashes first).
# Skipped with a message when clang-14 is absent.
add_test(NAME fuzz_smoke COMMAND ${PROJECT_SOURCE_DIR}/bench/fuzz.sh 20)
set_tests_properties(fuzz_smoke PROPERTIES TIMEOUT 900
  ENVIRONMENT "FUZZ_BUILD=${CMAKE_BINARY_DIR}/fuzz;FUZZ_JOBS=1")
