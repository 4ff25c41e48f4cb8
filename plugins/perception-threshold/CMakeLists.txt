cranio_add_plugin(perception_threshold SOURCES perception_threshold.cc OUTPUT_DIRECTORY ${CRANIO_PLUGIN_OUTPUT_DIR})
target_link_libraries(perception_threshold PRIVATE cranio::core)
target_compile_options(perception_threshold PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(perception_threshold PRIVATE CRANIO_DEFAULT_THRESHOLD_MODEL="${CRANIO_MODEL_DIR}/force-threshold.cpm")
