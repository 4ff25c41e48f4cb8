// SQLite database: one file, WAL journal, foreign keys on, versioned migrations.
//
// Thread safety: one connection guarded by a mutex; every use goes through with() or
// transaction(), which hold it. Never used from the control thread.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace cranio::storage {

class StorageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A prepared statement. Parameters are 1-based, columns 0-based, as in SQLite.
class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;

  Statement& bind(int index, int64_t value);
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view text);
  Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  Statement& bind_blob(int index, std::string_view bytes);
  Statement& bind_null(int index);

  // Advances; true while a row is available. Throws StorageError on failure.
  bool step();
  // Runs a statement that returns no rows.
  void run();

  int64_t column_int64(int column) const;
  double column_double(int column) const;
  std::string column_text(int column) const;
  bool column_is_null(int column) const;
  std::optional<std::string> column_optional_text(int column) const;

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_;
};

struct Migration {
  int version;
  const char* description;
  const char* sql;
};

// Every schema change the product has made, in order. Appended to, never edited.
const std::vector<Migration>& migrations();

class Database {
 public:
  // Opens (creating if needed) and migrates to the newest schema. Throws StorageError.
  explicit Database(const std::filesystem::path& file);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs `body(Database&)` holding the connection lock.
  template <typename Body>
  auto with(Body&& body) {
    std::lock_guard lock(mutex_);
    return body(*this);
  }

  // Runs `body(Database&)` in an IMMEDIATE transaction; rolls back if it throws.
  template <typename Body>
  auto transaction(Body&& body) {
    std::lock_guard lock(mutex_);
    exec("BEGIN IMMEDIATE");
    try {
      if constexpr (std::is_void_v<decltype(body(*this))>) {
        body(*this);
        exec("COMMIT");
      } else {
        auto result = body(*this);
        exec("COMMIT");
        return result;
      }
    } catch (...) {
      exec_noexcept("ROLLBACK");
      throw;
    }
  }

  // Only inside with()/transaction().
  Statement prepare(std::string_view sql) { return Statement(db_, sql); }
  void exec(std::string_view sql);
  int64_t last_insert_rowid() const;
  int changes() const;

  int schema_version();  // takes the lock
  const std::filesystem::path& file() const { return file_; }
  // Cheap liveness probe for /health.
  bool healthy() noexcept;

 private:
  void exec_noexcept(const char* sql) noexcept;
  void migrate();

  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
  std::mutex mutex_;
};

}  // namespace cranio::storage
