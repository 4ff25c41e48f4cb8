add_executable(unit_tests
  patient_frame_test.cc
  anatomical_phantom_test.cc
  bounded_json_test.cc
  import_budget_test.cc
  bone_dexels_test.cc
  completion_test.cc
  ring_estimate_test.cc
  groove_floor_test.cc
  config_test.cc
  executor_test.cc
  ct_truth_test.cc
  openapi_test.cc
  kinematics_test.cc
  tool_twist_test.cc
  tone_meter_test.cc
  trial_skull_test.cc
  loop_monitors_test.cc
  model_import_test.cc
  planner_test.cc
  ball_clearance_test.cc
  planner_ct_test.cc
  line_caster.cc
  plan_checker.cc
  synthetic_skull.cc
  plate_trial_test.cc
  recording_test.cc
  ply_header_test.cc
  registration_test.cc
  robust_icp_test.cc
  sim_cell_test.cc
  spiral_trial_test.cc
  router_test.cc
  session_setup_test.cc
  static_files_test.cc
  storage_test.cc
  url_test.cc
  volume_formats_test.cc
  volume_slice_test.cc
  thickness_map_test.cc
  igtl_messages_test.cc)
find_package(CGAL 5 REQUIRED)
find_package(ZLIB REQUIRED)
target_link_libraries(unit_tests PRIVATE PostgreSQL::PostgreSQL CGAL::CGAL ZLIB::ZLIB cranio_server cranio::registration GTest::gtest_main PkgConfig::LIBZIP ${VTK_LIBRARIES} gdcmMSFF)
cranio_precompile(unit_tests GTEST)
target_compile_options(unit_tests PRIVATE ${CRANIO_WARNINGS})
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 30)
target_compile_definitions(unit_tests PRIVATE CRANIO_OPENAPI_PATH="${PROJECT_SOURCE_DIR}/api/openapi.yaml")
target_compile_definitions(unit_tests PRIVATE CRANIO_SHARED_DATA="${CRANIO_SHARED_DATA}")
target_compile_definitions(unit_tests PRIVATE
  CRANIO_FUZZ_REGRESSIONS="${PROJECT_SOURCE_DIR}/fuzz/regressions")
target_compile_definitions(unit_tests PRIVATE CRANIO_PLUGIN_DIR="${CRANIO_PLUGIN_OUTPUT_DIR}")
add_dependencies(unit_tests hardware_sim perception_cma executor_projection executor_open_loop)
