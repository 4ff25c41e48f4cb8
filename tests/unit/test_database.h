// The store the storage and server tests run on: a SQLite file by default; when the
// environment names a PostgreSQL server (CRANIO_TEST_POSTGRES=postgresql://user@host:port/,
// set by tests/postgres/run_on_postgres.sh), a database of its own there for each test folder,
// so the same tests judge both backends.
#pragma once

#include <libpq-fe.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "util/hash.h"

namespace cranio::testing {

inline const char* test_postgres_prefix() {
  const char* p = std::getenv("CRANIO_TEST_POSTGRES");
  return p && *p ? p : nullptr;
}

// Creates database `name` on the test server unless it exists; returns its URL.
inline std::string test_postgres_database(const std::string& name) {
  const std::string prefix = test_postgres_prefix();
  PGconn* admin = PQconnectdb((prefix + "postgres").c_str());
  if (PQstatus(admin) != CONNECTION_OK) {
    const std::string why = PQerrorMessage(admin);
    PQfinish(admin);
    throw std::runtime_error("test PostgreSQL at " + prefix + ": " + why);
  }
  const std::string quoted = "\"" + name + "\"";
  PGresult* exists =
      PQexec(admin, ("SELECT 1 FROM pg_database WHERE datname = '" + name + "'").c_str());
  const bool found = PQresultStatus(exists) == PGRES_TUPLES_OK && PQntuples(exists) == 1;
  PQclear(exists);
  if (!found) PQclear(PQexec(admin, ("CREATE DATABASE " + quoted).c_str()));
  PQfinish(admin);
  return prefix + name;
}

// Where a test folder's store is: `dir/file` (SQLite) or its own PostgreSQL database, named
// from the folder and the file, so reopening the same folder finds the same data.
inline std::string test_database(const std::filesystem::path& dir,
                                 const std::string& file = "cranio.db") {
  if (!test_postgres_prefix()) return (dir / file).string();
  return test_postgres_database("t_" + sha256_hex((dir / file).string()).substr(0, 24));
}

inline bool testing_postgres() {
  return test_postgres_prefix() != nullptr;
}

}  // namespace cranio::testing
