configure_file(version.h.in ${CMAKE_BINARY_DIR}/generated/cranio/version.h @ONLY)

# Everything but main(), so tests and tools link the same code craniod runs.
add_library(cranio_server STATIC
  app.cc
  cell_description.cc
  child_process.cc
  cloud_reader.cc
  model_import_child.cc
  config.cc
  config_check.cc
  install_layout.cc
  data_dir_lock.cc
  json_transform.cc
  log.cc
  model_cache.cc
  http/event_hub.cc
  http/http_server.cc
  http/tls_context.cc
  http/router.cc
  http/static_files.cc
  http/types.cc
  http/url.cc
  http/websocket_session.cc
  http/worker_pool.cc
  igtl/igtl_messages.cc
  igtl/igtl_server.cc
  plugin_host/plugin_host.cc
  session/control_loop.cc
  session/live_session.cc
  session/loop_monitors.cc
  session/replay.cc
  session/session_manager.cc
  session/session_setup.cc
  session/tool_twist_setup.cc
  session/session_store.cc
  session/sound_bands.cc
  routes/audit_routes.cc
  routes/blob_routes.cc
  routes/event_stream.cc
  routes/model_routes.cc
  routes/plan_routes.cc
  routes/registration_routes.cc
  routes/session_routes.cc
  routes/plugin_routes.cc
  routes/system_routes.cc
  routes/token_routes.cc
  store/catalog_store.cc
  store/robot_lease.cc)
target_include_directories(cranio_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_BINARY_DIR}/generated)
target_compile_definitions(cranio_server PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW
  PRIVATE CRANIO_BUILD_CELL_DIR="${CRANIO_BUILD_CELL_DIR}")
target_link_libraries(cranio_server PUBLIC cranio::core cranio::registration Boost::headers Boost::program_options
  cranio::openigtlink OpenSSL::SSL OpenSSL::Crypto
  nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS} Threads::Threads)
target_compile_options(cranio_server PRIVATE ${CRANIO_WARNINGS})
cranio_precompile(cranio_server BEAST)

add_executable(craniod main.cc)
target_link_libraries(craniod PRIVATE cranio_server)
target_compile_options(craniod PRIVATE ${CRANIO_WARNINGS})
install(TARGETS craniod RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
