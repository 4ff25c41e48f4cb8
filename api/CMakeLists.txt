# cranio::api — the plugin C ABI and its header-only C++ helper. This is what a plugin
# author gets from find_package(Cranio).
add_library(cranio_api INTERFACE)
add_library(cranio::api ALIAS cranio_api)
target_include_directories(cranio_api INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(cranio_api PROPERTIES EXPORT_NAME api)

install(TARGETS cranio_api EXPORT CranioTargets)
install(FILES cranio/plugin.h cranio/plugin.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cranio)
install(FILES openapi.yaml DESTINATION ${CMAKE_INSTALL_DATADIR}/cranio OPTIONAL)

include(CMakePackageConfigHelpers)
set(CRANIO_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Cranio)
install(EXPORT CranioTargets NAMESPACE cranio:: DESTINATION ${CRANIO_CMAKE_DIR})
configure_package_config_file(CranioConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/CranioConfig.cmake INSTALL_DESTINATION ${CRANIO_CMAKE_DIR})
# The ABI major is the compatibility line: a 1.x host loads plugins built against 1.y, y <= x.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/CranioConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/CranioConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/CranioConfigVersion.cmake
  ${PROJECT_SOURCE_DIR}/cmake/CranioPlugin.cmake
  DESTINATION ${CRANIO_CMAKE_DIR})
