// The case store's database: SQLite (one file, WAL journal, foreign keys on) by default, or
// PostgreSQL for a fleet of craniods sharing one store (a postgresql:// URL). The same
// versioned migrations and the same statements run on both; where their SQL differs the
// caller asks dialect(). Parameters are written `?` (numbered for PostgreSQL here).
//
// Thread safety: one connection guarded by a mutex; every use goes through with() or
// transaction(), which hold it. Never used from the control thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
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

enum class Dialect { kSqlite, kPostgres };

// One backend's statement (database.cc: SQLite; postgres_backend.cc: libpq).
class StatementBackend {
 public:
  virtual ~StatementBackend() = default;
  virtual void bind_int64(int index, int64_t value) = 0;
  virtual void bind_double(int index, double value) = 0;
  virtual void bind_text(int index, std::string_view text) = 0;
  virtual void bind_null(int index) = 0;
  virtual bool step() = 0;
  virtual int64_t column_int64(int column) const = 0;
  virtual double column_double(int column) const = 0;
  virtual std::string column_text(int column) const = 0;
  virtual bool column_is_null(int column) const = 0;
};

class ConnectionBackend {
 public:
  virtual ~ConnectionBackend() = default;
  virtual Dialect dialect() const = 0;
  virtual std::unique_ptr<StatementBackend> prepare(std::string_view sql) = 0;
  virtual void exec(std::string_view sql) = 0;
  virtual void exec_noexcept(const char* sql) noexcept = 0;
  virtual int64_t last_insert_id() = 0;
  virtual int changes() const = 0;
  // The DDL of a migration in this backend's types (written for SQLite).
  virtual std::string ddl(std::string_view sqlite_ddl) const = 0;
  virtual const char* begin_sql() const = 0;  // a write transaction's start
};

// A prepared statement. Parameters are 1-based, columns 0-based, as in SQLite.
class Statement {
 public:
  explicit Statement(std::unique_ptr<StatementBackend> backend) : b_(std::move(backend)) {}

  Statement& bind(int index, int64_t value) { return b_->bind_int64(index, value), *this; }
  Statement& bind(int index, double value) { return b_->bind_double(index, value), *this; }
  Statement& bind(int index, std::string_view text) { return b_->bind_text(index, text), *this; }
  Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  Statement& bind_null(int index) { return b_->bind_null(index), *this; }

  // Advances; true while a row is available. Throws StorageError on failure.
  bool step() { return b_->step(); }
  // Runs a statement that returns no rows.
  void run() {
    while (step()) {
    }
  }

  int64_t column_int64(int column) const { return b_->column_int64(column); }
  double column_double(int column) const { return b_->column_double(column); }
  std::string column_text(int column) const { return b_->column_text(column); }
  bool column_is_null(int column) const { return b_->column_is_null(column); }
  std::optional<std::string> column_optional_text(int column) const {
    if (column_is_null(column)) return std::nullopt;
    return column_text(column);
  }

 private:
  std::unique_ptr<StatementBackend> b_;
};

struct Migration {
  int version;
  const char* description;
  const char* sql;
};

// Every schema change the product has made, in order. Appended to, never edited.
const std::vector<Migration>& migrations();

// True for a location that names a PostgreSQL database (postgresql:// or postgres://).
bool is_postgres_url(std::string_view location);

class Database {
 public:
  // Opens (creating if needed) and migrates to the newest schema. Throws StorageError.
  explicit Database(const std::filesystem::path& file);
  // A SQLite file path or a postgresql:// URL (libpq's form; the password may come from
  // ~/.pgpass or PGPASSWORD rather than the URL).
  static std::unique_ptr<Database> open(const std::string& location);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs `body(Database&)` holding the connection lock.
  template <typename Body>
  auto with(Body&& body) {
    std::lock_guard lock(mutex_);
    return body(*this);
  }

  // Runs `body(Database&)` in a write transaction; rolls back if it throws.
  template <typename Body>
  auto transaction(Body&& body) {
    std::lock_guard lock(mutex_);
    exec(conn_->begin_sql());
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
      conn_->exec_noexcept("ROLLBACK");
      throw;
    }
  }

  // Only inside with()/transaction().
  Statement prepare(std::string_view sql) { return Statement(conn_->prepare(sql)); }
  void exec(std::string_view sql) { conn_->exec(sql); }
  int64_t last_insert_rowid() { return conn_->last_insert_id(); }
  int changes() const { return conn_->changes(); }
  Dialect dialect() const { return conn_->dialect(); }

  int schema_version();  // takes the lock
  // Where it is, for logs: the file, or the URL without its password.
  const std::string& location() const { return location_; }
  // Cheap liveness probe for /health.
  bool healthy() noexcept;

 private:
  Database(std::unique_ptr<ConnectionBackend> conn, std::string location);
  void migrate();

  std::string location_;
  std::unique_ptr<ConnectionBackend> conn_;
  std::mutex mutex_;
};

// The backends (database.cc, postgres_backend.cc).
std::unique_ptr<ConnectionBackend> open_sqlite(const std::filesystem::path& file);
std::unique_ptr<ConnectionBackend> open_postgres(const std::string& url);
// A URL with its password replaced by "***".
std::string redact_url(const std::string& url);

}  // namespace cranio::storage
