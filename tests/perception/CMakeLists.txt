# Perception: the network (libtorch) and its control-cycle engine, ABF, features, training.
add_executable(perception_tests
  abf_test.cc
  blocks_test.cc
  cma_engine_test.cc
  features_test.cc
  replay_test.cc
  shipped_model_test.cc
  training_test.cc)
target_link_libraries(perception_tests PRIVATE cranio::perception_train GTest::gtest_main)
cranio_precompile(perception_tests GTEST HEADERS <torch/torch.h>)
target_compile_options(perception_tests PRIVATE ${CRANIO_WARNINGS})
# One OpenMP thread: ctest runs suites side by side, and spin-waiting threads starve each other.
gtest_discover_tests(perception_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
target_compile_definitions(perception_tests PRIVATE CRANIO_MODEL_DIR="${CRANIO_MODEL_DIR}")
