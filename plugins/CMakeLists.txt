# One folder per plugin; each is built with cranio_add_plugin() into ${CRANIO_PLUGIN_OUTPUT_DIR}.
add_subdirectory(planner-spiral)
add_subdirectory(hardware-sim)
add_subdirectory(perception-cma)
add_subdirectory(perception-threshold)
add_subdirectory(executor)
add_subdirectory(hardware-fri)
