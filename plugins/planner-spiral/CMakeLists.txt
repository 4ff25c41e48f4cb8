cranio_add_plugin(planner_spiral SOURCES planner_spiral.cc OUTPUT_DIRECTORY ${CRANIO_PLUGIN_OUTPUT_DIR})
target_link_libraries(planner_spiral PRIVATE cranio::core)
target_compile_options(planner_spiral PRIVATE ${CRANIO_WARNINGS})
