# Integration tests: the real craniod binary, started on an ephemeral port, spoken to over
# real TCP (HTTP and WebSocket).
add_executable(integration_tests
  craniod_process.cc
  http_client.cc
  api_test.cc
  auth_test.cc
  limits_test.cc
  hostile_input_test.cc
  igtl_test.cc
  abuse_test.cc
  lifecycle_test.cc
  motion_safety_test.cc
  planning_test.cc
  real_anatomy_test.cc
  registration_api_test.cc
  session_test.cc
  tls_test.cc
  fleet_test.cc
  websocket_test.cc)
find_package(ZLIB REQUIRED)
target_link_libraries(integration_tests PRIVATE PostgreSQL::PostgreSQL cranio_server GTest::gtest_main ZLIB::ZLIB
  PkgConfig::LIBZIP gdcmMSFF cranio::openigtlink)
cranio_precompile(integration_tests GTEST BEAST)
target_compile_options(integration_tests PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(integration_tests PRIVATE
  CRANIOD_PATH="$<TARGET_FILE:craniod>"
  CRANIO_PHANTOM_PATH="$<TARGET_FILE:cranio-phantom>"
  CRANIO_FIXTURE_DIR="${CMAKE_BINARY_DIR}/tests/contract/fixtures"
  CRANIO_PLUGIN_DIR="${CRANIO_PLUGIN_OUTPUT_DIR}"
  CRANIO_SHARED_DATA="${CRANIO_SHARED_DATA}"
  CRANIO_MODEL_DIR="${CRANIO_MODEL_DIR}"
  CRANIO_FUZZ_REGRESSIONS="${PROJECT_SOURCE_DIR}/fuzz/regressions"
  CRANIO_FUZZ_CONTAINED="${PROJECT_SOURCE_DIR}/fuzz/contained")
add_dependencies(integration_tests craniod cranio-phantom planner_spiral hardware_sim hardware_fri perception_cma perception_threshold
  executor_projection executor_stop executor_open_loop ${CRANIO_FIXTURES})
gtest_discover_tests(integration_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 180)

add_test(NAME rest_examples
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/rest_examples.sh $<TARGET_FILE:craniod>
          ${PROJECT_SOURCE_DIR}/examples/rest ${CRANIO_PLUGIN_OUTPUT_DIR} $<TARGET_FILE:cranio-camera>)
set_tests_properties(rest_examples PROPERTIES TIMEOUT 180)

add_test(NAME cli_tools
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_tools.sh $<TARGET_FILE:cranio-phantom>
          $<TARGET_FILE:cranio-plan> ${CRANIO_SHARED_DATA} $<TARGET_FILE:cranio-sim>
          $<TARGET_FILE:cranio-camera> $<TARGET_FILE:cranio-registration-eval>
          $<TARGET_FILE:cranio-ring-calibrate>)
set_tests_properties(cli_tools PROPERTIES TIMEOUT 120)

add_test(NAME perception_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/perception_cli.sh $<TARGET_FILE:cranio-sim>
          $<TARGET_FILE:cranio-train> $<TARGET_FILE:cranio-eval>)
set_tests_properties(perception_cli PROPERTIES TIMEOUT 180)

add_test(NAME experiment_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiment_cli.sh $<TARGET_FILE:cranio-experiment>
          $<TARGET_FILE:cranio-eval>)
set_tests_properties(experiment_cli PROPERTIES TIMEOUT 180)

add_test(NAME install_layout
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(install_layout PROPERTIES TIMEOUT 300)

# The store's tests again on a throw-away PostgreSQL cluster (skipped, and said so, without a
# PostgreSQL server binary).
add_test(NAME postgres_store
  COMMAND ${PROJECT_SOURCE_DIR}/tests/postgres/run_on_postgres.sh ${PROJECT_BINARY_DIR})
set_tests_properties(postgres_store PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
