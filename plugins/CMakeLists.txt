# One folder per plugin; each is built with cranio_add_plugin() into ${CRANIO_PLUGIN_OUTPUT_DIR}.
add_subdirectory(planner-spiral)
add_subdirectory(hardware-sim)
add_subdirectory(perception-cma)
add_subdirectory(perception-threshold)
add_subdirectory(executor)
add_subdirectory(hardware-fri)

# Installed where an installed craniod looks by default (server/install_layout.h): a fixed
# lib/cranio/plugins, so that each plugin also finds share/cranio/models at ../../../share.
set(CRANIO_INSTALLED_PLUGINS planner_spiral hardware_sim hardware_fri perception_cma
    perception_threshold executor_projection executor_stop executor_open_loop)
file(RELATIVE_PATH CRANIO_PLUGIN_TO_LIBDIR /prefix/lib/cranio/plugins /prefix/${CMAKE_INSTALL_LIBDIR})
set_target_properties(${CRANIO_INSTALLED_PLUGINS} PROPERTIES
  INSTALL_RPATH "$ORIGIN/${CRANIO_PLUGIN_TO_LIBDIR}")
install(TARGETS ${CRANIO_INSTALLED_PLUGINS} LIBRARY DESTINATION lib/cranio/plugins)
