# libcranio_core: geometry, planning, perception, execution, simulation and storage.
# No network and no dlopen here (see docs/architecture in README).
add_library(cranio_core STATIC
  auth/roles.cc
  auth/token_store.cc
  storage/audit_log.cc
  storage/blob_store.cc
  storage/database.cc
  storage/migrations.cc
  util/clock.cc
  util/hash.cc)
add_library(cranio::core ALIAS cranio_core)
target_include_directories(cranio_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cranio_core PUBLIC cranio::api SQLite::SQLite3 OpenSSL::Crypto Threads::Threads)
target_compile_options(cranio_core PRIVATE ${CRANIO_WARNINGS})
