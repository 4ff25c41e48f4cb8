# Perception: the network (libtorch) and its control-cycle engine, ABF, features, training.
add_executable(perception_tests
  abf_test.cc
  blocks_test.cc
  cma_engine_test.cc
  features_test.cc
  training_test.cc)
target_link_libraries(perception_tests PRIVATE cranio::perception_train GTest::gtest_main)
target_compile_options(perception_tests PRIVATE ${CRANIO_WARNINGS})
gtest_discover_tests(perception_tests DISCOVERY_TIMEOUT 60)
