// The PostgreSQL backend over libpq: text parameters and results, `?` numbered to `$n`, the
// SQLite DDL of the migrations mapped to PostgreSQL's types.
#include <libpq-fe.h>

#include <charconv>
#include <cstdio>
#include <regex>

#include "storage/database.h"

namespace cranio::storage {
namespace {

// `?` outside quotes → $1, $2, … (the statements here quote with '…' only).
std::string number_parameters(std::string_view sql) {
  std::string out;
  out.reserve(sql.size() + 16);
  bool quoted = false;
  int n = 0;
  for (const char c : sql) {
    if (c == '\'') quoted = !quoted;
    if (c == '?' && !quoted) {
      out += '$' + std::to_string(++n);
    } else {
      out += c;
    }
  }
  return out;
}

// No statement of craniod's takes seconds; one that waits this long is waiting on a lock or a
// dead network, and holding the store's mutex meanwhile (the robot lease's renewal included).
constexpr const char* kStatementTimeout = "SET statement_timeout = '5s'";

// libpq's defaults wait for a dead server for minutes (no connect timeout, the kernel's TCP
// retries): a store that does not answer within seconds must fail so the robot lease notices.
// What the URL sets itself is kept.
std::string with_timeouts(const std::string& url) {
  std::string out = url;
  char sep = url.find('?') == std::string::npos ? '?' : '&';
  for (const char* kv : {"connect_timeout=5", "keepalives=1", "keepalives_idle=5",
                         "keepalives_interval=2", "keepalives_count=2", "tcp_user_timeout=8000"}) {
    const std::string key = std::string(kv).substr(0, std::string(kv).find('=') + 1);
    if (url.find(key) != std::string::npos) continue;
    out += sep;
    out += kv;
    sep = '&';
  }
  return out;
}

struct ResultFree {
  void operator()(PGresult* r) const { PQclear(r); }
};
using Result = std::unique_ptr<PGresult, ResultFree>;

class PostgresConnection;

class PostgresStatement final : public StatementBackend {
 public:
  PostgresStatement(PostgresConnection& conn, std::string_view sql)
      : conn_(conn), sql_(number_parameters(sql)) {}

  void bind_int64(int index, int64_t value) override { set(index, std::to_string(value)); }
  void bind_double(int index, double value) override {
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", value);
    set(index, text);
  }
  void bind_text(int index, std::string_view text) override { set(index, std::string(text)); }
  void bind_null(int index) override {
    grow(index);
    params_[size_t(index - 1)].reset();
  }
  bool step() override;
  int64_t column_int64(int column) const override {
    const char* v = value(column);
    if (!v || !*v) return 0;
    if (v[0] == 't' && v[1] == 0) return 1;  // a boolean column reads as SQLite's 0/1
    if (v[0] == 'f' && v[1] == 0) return 0;
    int64_t out = 0;
    std::from_chars(v, v + std::char_traits<char>::length(v), out);
    return out;
  }
  double column_double(int column) const override {
    const char* v = value(column);
    return v ? std::strtod(v, nullptr) : 0.0;
  }
  std::string column_text(int column) const override {
    const char* v = value(column);
    return v ? std::string(v, size_t(PQgetlength(result_.get(), row_, column))) : std::string();
  }
  bool column_is_null(int column) const override {
    return !result_ || PQgetisnull(result_.get(), row_, column);
  }

 private:
  void grow(int index) {
    if (index < 1) throw StorageError("bind: parameter index " + std::to_string(index));
    if (params_.size() < size_t(index)) params_.resize(size_t(index));
  }
  void set(int index, std::string text) {
    grow(index);
    params_[size_t(index - 1)] = std::move(text);
  }
  const char* value(int column) const {
    if (!result_ || row_ < 0 || row_ >= PQntuples(result_.get()) || column < 0 ||
        column >= PQnfields(result_.get()) || PQgetisnull(result_.get(), row_, column))
      return nullptr;
    return PQgetvalue(result_.get(), row_, column);
  }

  PostgresConnection& conn_;
  std::string sql_;
  std::vector<std::optional<std::string>> params_;
  Result result_;
  bool executed_ = false;
  int row_ = -1;
};

class PostgresConnection final : public ConnectionBackend {
 public:
  explicit PostgresConnection(const std::string& url)
      : conn_(PQconnectdb(with_timeouts(url).c_str())) {
    if (!conn_ || PQstatus(conn_) != CONNECTION_OK) {
      const std::string why = conn_ ? PQerrorMessage(conn_) : "out of memory";
      PQfinish(conn_);
      conn_ = nullptr;
      throw StorageError("cannot connect to PostgreSQL " + redact_url(url) + ": " + trim(why));
    }
    // Quiet NOTICEs (CREATE TABLE IF NOT EXISTS on an existing table) and UTC timestamps.
    exec("SET client_min_messages = warning");
    exec("SET TIME ZONE 'UTC'");
    exec(kStatementTimeout);
  }
  ~PostgresConnection() override { PQfinish(conn_); }

  Dialect dialect() const override { return Dialect::kPostgres; }
  std::unique_ptr<StatementBackend> prepare(std::string_view sql) override {
    return std::make_unique<PostgresStatement>(*this, sql);
  }
  void exec(std::string_view sql) override {
    const std::string text(sql);
    Result r = with_retry(text, [&] { return PQexec(conn_, text.c_str()); });
    check(r.get(), sql);
  }
  void exec_noexcept(const char* sql) noexcept override { PQclear(PQexec(conn_, sql)); }
  int64_t last_insert_id() override {
    Result r(PQexec(conn_, "SELECT lastval()"));
    check(r.get(), "SELECT lastval()");
    return std::strtoll(PQgetvalue(r.get(), 0, 0), nullptr, 10);
  }
  int changes() const override { return changes_; }
  std::string ddl(std::string_view sqlite_ddl) const override {
    // The migrations are written for SQLite: its rowid key becomes an identity column, its
    // 64-bit INTEGER PostgreSQL's BIGINT, REAL a double.
    std::string s(sqlite_ddl);
    s = std::regex_replace(s, std::regex(R"(\bINTEGER PRIMARY KEY\b)"),
                           "BIGINT GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY");
    s = std::regex_replace(s, std::regex(R"(\bINTEGER\b)"), "BIGINT");
    s = std::regex_replace(s, std::regex(R"(\bREAL\b)"), "DOUBLE PRECISION");
    return s;
  }
  const char* begin_sql() const override { return "BEGIN"; }

  Result run(const std::string& sql, const std::vector<std::optional<std::string>>& params) {
    std::vector<const char*> values(params.size());
    for (size_t i = 0; i < params.size(); ++i) values[i] = params[i] ? params[i]->c_str() : nullptr;
    Result r = with_retry(sql, [&] {
      return PQexecParams(conn_, sql.c_str(), int(params.size()), nullptr, values.data(), nullptr,
                          nullptr, 0);
    });
    check(r.get(), sql);
    return r;
  }

 private:
  // A database restart or a network cut leaves the connection bad, which libpq learns only
  // when a statement fails. A read outside a transaction is then sent again once on a new
  // connection, so the store heals without restarting craniod. A write is not (it may have
  // committed before the connection died: sent twice it would write twice): it fails, as
  // does anything inside a transaction (gone with the connection: the caller rolls back), and
  // the next statement connects again.
  template <typename Send>
  Result with_retry(std::string_view sql, Send send) {
    if (PQstatus(conn_) != CONNECTION_OK) reconnect();
    const bool autocommit = PQtransactionStatus(conn_) == PQTRANS_IDLE;
    const bool read =
        sql.starts_with("SELECT") || sql.starts_with("SET ") || sql == "BEGIN";  // nothing done yet
    Result r(send());
    const auto status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK &&
        PQstatus(conn_) == CONNECTION_BAD && autocommit && read) {
      reconnect();
      r.reset(send());
    }
    return r;
  }
  void reconnect() {
    PQreset(conn_);
    if (PQstatus(conn_) != CONNECTION_OK)
      throw StorageError("PostgreSQL connection lost: " + trim(PQerrorMessage(conn_)));
    PQclear(PQexec(conn_, "SET client_min_messages = warning"));
    PQclear(PQexec(conn_, "SET TIME ZONE 'UTC'"));
    PQclear(PQexec(conn_, kStatementTimeout));
  }
  static std::string trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }
  void check(PGresult* r, std::string_view sql) {
    const auto status = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK)
      throw StorageError("'" + std::string(sql.substr(0, 60)) +
                         "': " + trim(r ? PQresultErrorMessage(r) : PQerrorMessage(conn_)));
    const char* n = PQcmdTuples(r);
    changes_ = n && *n ? std::atoi(n) : 0;
  }

  PGconn* conn_ = nullptr;
  int changes_ = 0;
};

bool PostgresStatement::step() {
  if (!executed_) {
    result_ = conn_.run(sql_, params_);
    executed_ = true;
  }
  ++row_;
  return row_ < PQntuples(result_.get());
}

}  // namespace

std::unique_ptr<ConnectionBackend> open_postgres(const std::string& url) {
  return std::make_unique<PostgresConnection>(url);
}

}  // namespace cranio::storage
