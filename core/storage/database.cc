#include "storage/database.h"

#include <sqlite3.h>

#include "util/clock.h"

namespace cranio::storage {
namespace {

[[noreturn]] void fail(sqlite3* db, std::string_view what) {
  throw StorageError(std::string(what) + ": " + (db ? sqlite3_errmsg(db) : "no connection"));
}

class SqliteStatement final : public StatementBackend {
 public:
  SqliteStatement(sqlite3* db, std::string_view sql) : db_(db) {
    if (sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt_, nullptr) !=
        SQLITE_OK)
      fail(db_, "prepare '" + std::string(sql.substr(0, 60)) + "'");
  }
  ~SqliteStatement() override { sqlite3_finalize(stmt_); }

  void bind_int64(int index, int64_t value) override {
    if (sqlite3_bind_int64(stmt_, index, value) != SQLITE_OK) fail(db_, "bind");
  }
  void bind_double(int index, double value) override {
    if (sqlite3_bind_double(stmt_, index, value) != SQLITE_OK) fail(db_, "bind");
  }
  void bind_text(int index, std::string_view text) override {
    if (sqlite3_bind_text(stmt_, index, text.data(), static_cast<int>(text.size()),
                          SQLITE_TRANSIENT) != SQLITE_OK)
      fail(db_, "bind");
  }
  void bind_null(int index) override {
    if (sqlite3_bind_null(stmt_, index) != SQLITE_OK) fail(db_, "bind");
  }
  bool step() override {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail(db_, "step");
  }
  int64_t column_int64(int column) const override { return sqlite3_column_int64(stmt_, column); }
  double column_double(int column) const override { return sqlite3_column_double(stmt_, column); }
  std::string column_text(int column) const override {
    const auto* text = sqlite3_column_text(stmt_, column);
    const int n = sqlite3_column_bytes(stmt_, column);
    return text ? std::string(reinterpret_cast<const char*>(text), static_cast<size_t>(n))
                : std::string();
  }
  bool column_is_null(int column) const override {
    return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

class SqliteConnection final : public ConnectionBackend {
 public:
  explicit SqliteConnection(const std::filesystem::path& file) {
    if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
    const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
    if (sqlite3_open_v2(file.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
      std::string message = "open " + file.string() + ": " + sqlite3_errmsg(db_);
      sqlite3_close(db_);
      db_ = nullptr;
      throw StorageError(message);
    }
    // WAL keeps readers off writers' backs; synchronous=FULL because an accepted plan or
    // session record must survive a power cut, and writes here are rare.
    try {
      exec("PRAGMA journal_mode=WAL");
      exec("PRAGMA synchronous=FULL");
      exec("PRAGMA foreign_keys=ON");
      sqlite3_busy_timeout(db_, 5000);
    } catch (...) {
      sqlite3_close(db_);  // no destructor for a constructor that throws
      db_ = nullptr;
      throw;
    }
  }
  ~SqliteConnection() override { sqlite3_close(db_); }

  Dialect dialect() const override { return Dialect::kSqlite; }
  std::unique_ptr<StatementBackend> prepare(std::string_view sql) override {
    return std::make_unique<SqliteStatement>(db_, sql);
  }
  void exec(std::string_view sql) override {
    char* message = nullptr;
    const std::string text(sql);
    if (sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      std::string what = "exec '" + text.substr(0, 60) + "': " + (message ? message : "?");
      sqlite3_free(message);
      throw StorageError(what);
    }
  }
  void exec_noexcept(const char* sql) noexcept override {
    sqlite3_exec(db_, sql, nullptr, nullptr, nullptr);
  }
  int64_t last_insert_id() override { return sqlite3_last_insert_rowid(db_); }
  int changes() const override { return sqlite3_changes(db_); }
  std::string ddl(std::string_view sqlite_ddl) const override { return std::string(sqlite_ddl); }
  const char* begin_sql() const override { return "BEGIN IMMEDIATE"; }

 private:
  sqlite3* db_ = nullptr;
};

}  // namespace

std::unique_ptr<ConnectionBackend> open_sqlite(const std::filesystem::path& file) {
  return std::make_unique<SqliteConnection>(file);
}

bool is_postgres_url(std::string_view location) {
  return location.starts_with("postgresql://") || location.starts_with("postgres://");
}

std::string redact_url(const std::string& url) {
  std::string out = url;
  // scheme://user:password@host… → scheme://user:***@host…
  const auto scheme = out.find("://");
  if (scheme == std::string::npos) return out;
  const auto at = out.find('@', scheme + 3);
  const auto colon = out.find(':', scheme + 3);
  if (at != std::string::npos && colon != std::string::npos && colon < at)
    out = out.substr(0, colon + 1) + "***" + out.substr(at);
  // …?password=secret&… → …?password=***&…
  for (auto p = out.find("password="); p != std::string::npos; p = out.find("password=", p + 1)) {
    if (p > 0 && out[p - 1] != '?' && out[p - 1] != '&') continue;
    const auto end = out.find('&', p);
    out = out.substr(0, p + 9) + "***" + (end == std::string::npos ? "" : out.substr(end));
  }
  return out;
}

Database::Database(const std::filesystem::path& file)
    : Database(open_sqlite(file), file.string()) {}

Database::Database(std::unique_ptr<ConnectionBackend> conn, std::string location)
    : location_(std::move(location)), conn_(std::move(conn)) {
  std::lock_guard lock(mutex_);
  migrate();
}

std::unique_ptr<Database> Database::open(const std::string& location) {
  if (is_postgres_url(location))
    return std::unique_ptr<Database>(new Database(open_postgres(location), redact_url(location)));
  return std::make_unique<Database>(std::filesystem::path(location));
}

Database::~Database() = default;

int Database::schema_version() {
  std::lock_guard lock(mutex_);
  Statement s = prepare("SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
  return s.step() ? static_cast<int>(s.column_int64(0)) : 0;
}

bool Database::healthy() noexcept {
  try {
    std::lock_guard lock(mutex_);
    Statement s = prepare("SELECT 1");
    return s.step() && s.column_int64(0) == 1;
  } catch (...) {
    return false;
  }
}

void Database::migrate() {
  // On a store shared by a fleet two craniods may start together: the table is created under
  // a lock too (PostgreSQL's CREATE TABLE IF NOT EXISTS races otherwise).
  exec(conn_->begin_sql());
  try {
    if (dialect() == Dialect::kPostgres) exec("SET LOCAL statement_timeout = 0");
    if (dialect() == Dialect::kPostgres) exec("SELECT pg_advisory_xact_lock(7226427)");
    exec(conn_->ddl(
        "CREATE TABLE IF NOT EXISTS schema_migrations ("
        " version INTEGER PRIMARY KEY, description TEXT NOT NULL, applied_at TEXT NOT NULL)"));
    exec("COMMIT");
  } catch (...) {
    conn_->exec_noexcept("ROLLBACK");
    throw;
  }
  // Two craniods starting on one PostgreSQL store must not both apply a migration: the
  // transaction below takes a lock on the table first (SQLite's BEGIN IMMEDIATE is one).
  for (const Migration& m : migrations()) {
    exec(conn_->begin_sql());
    try {
      // Waiting for another craniod's migration, or a long one, is not a stuck statement.
      if (dialect() == Dialect::kPostgres) exec("SET LOCAL statement_timeout = 0");
      if (dialect() == Dialect::kPostgres) exec("LOCK TABLE schema_migrations IN EXCLUSIVE MODE");
      int current = 0;
      {
        Statement s = prepare("SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
        if (s.step()) current = static_cast<int>(s.column_int64(0));
      }
      const auto& all = migrations();
      if (!all.empty() && current > all.back().version)
        throw StorageError("database " + location_ + " has schema version " +
                           std::to_string(current) + ", newer than this build knows (" +
                           std::to_string(all.back().version) + "); refusing to open it");
      if (m.version > current) {
        exec(conn_->ddl(m.sql));
        prepare("INSERT INTO schema_migrations(version, description, applied_at) VALUES(?,?,?)")
            .bind(1, static_cast<int64_t>(m.version))
            .bind(2, m.description)
            .bind(3, utc_now_iso8601())
            .run();
      }
      exec("COMMIT");
    } catch (...) {
      conn_->exec_noexcept("ROLLBACK");
      throw;
    }
  }
}

}  // namespace cranio::storage
