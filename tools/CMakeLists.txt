add_executable(cranio-plugins cranio_plugins.cc)
target_link_libraries(cranio-plugins PRIVATE cranio_server)
target_compile_options(cranio-plugins PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-plugins RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-phantom cranio_phantom.cc)
target_link_libraries(cranio-phantom PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-phantom PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-phantom RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-plan cranio_plan.cc)
target_link_libraries(cranio-plan PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-plan PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-plan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(cranio-sim cranio_sim.cc)
target_link_libraries(cranio-sim PRIVATE cranio::core Boost::program_options)
target_compile_options(cranio-sim PRIVATE ${CRANIO_WARNINGS})
install(TARGETS cranio-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
