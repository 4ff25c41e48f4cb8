cranio_add_plugin(perception_cma SOURCES perception_cma.cc OUTPUT_DIRECTORY ${CRANIO_PLUGIN_OUTPUT_DIR})
target_link_libraries(perception_cma PRIVATE cranio::core)
target_compile_options(perception_cma PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(perception_cma PRIVATE CRANIO_DEFAULT_MODEL="${CRANIO_MODEL_DIR}/cma-craniotomy.cpm")
