add_executable(cranio-plugins cranio_plugins.cc)
target_link_libraries(cranio-plugins PRIVATE cranio_server)
target_compile_options(cranio-plugins PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-plugins RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-phantom cranio_phantom.cc)
target_link_libraries(cranio-phantom PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-phantom PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(cranio-phantom PRIVATE
  CRANIO_DEFAULT_SKULL_MESH="${CRANIO_SHARED_DATA}/meshes/skull-outer.obj")
install(TARGETS cranio-phantom RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-plan cranio_plan.cc)
target_link_libraries(cranio-plan PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-plan PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-plan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-sim cranio_sim.cc)
target_link_libraries(cranio-sim PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-sim PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(cranio-sim PRIVATE CRANIO_DEFAULT_URDF="${CRANIO_SHARED_DATA}/robot/iiwa14.urdf")
install(TARGETS cranio-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-train cranio_train.cc)
target_link_libraries(cranio-train PRIVATE cranio::perception_train Boost::program_options)
target_compile_options(cranio-train PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-train RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-eval cranio_eval.cc)
target_link_libraries(cranio-eval PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-eval PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-ring-calibrate cranio_ring_calibrate.cc)
target_link_libraries(cranio-ring-calibrate PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-ring-calibrate PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-ring-calibrate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-experiment cranio_experiment.cc)
target_link_libraries(cranio-experiment PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-experiment PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(cranio-experiment PRIVATE
  CRANIO_DEFAULT_URDF="${CRANIO_SHARED_DATA}/robot/iiwa14.urdf"
  CRANIO_DEFAULT_MODEL="${CRANIO_MODEL_DIR}/cma-craniotomy.cpm"
  CRANIO_DEFAULT_SKULL_MESH="${CRANIO_SHARED_DATA}/meshes/skull-outer.obj")
install(TARGETS cranio-experiment RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-camera cranio_camera.cc)
target_link_libraries(cranio-camera PRIVATE cranio::registration Boost::program_options)
target_compile_options(cranio-camera PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(cranio-camera PRIVATE CRANIO_SHARED_DATA="${CRANIO_SHARED_DATA}")
install(TARGETS cranio-camera RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-registration-eval cranio_registration_eval.cc)
target_link_libraries(cranio-registration-eval PRIVATE cranio::registration Boost::program_options)
target_compile_options(cranio-registration-eval PRIVATE ${CRANIO_WARNINGS})
target_compile_definitions(cranio-registration-eval PRIVATE CRANIO_SHARED_DATA="${CRANIO_SHARED_DATA}")
install(TARGETS cranio-registration-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
