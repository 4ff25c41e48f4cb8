#include "auth/token_store.h"

#include "util/clock.h"
#include "util/hash.h"

namespace cranio::auth {
namespace {

constexpr const char* kColumns = "id, name, role, prefix, created_at, created_by, revoked_at";

TokenInfo read_row(const storage::Statement& s) {
  TokenInfo t;
  t.id = s.column_int64(0);
  t.name = s.column_text(1);
  t.role = parse_role(s.column_text(2)).value_or(Role::kViewer);
  t.prefix = s.column_text(3);
  t.created_at = s.column_text(4);
  if (!s.column_is_null(5)) t.created_by = s.column_int64(5);
  t.revoked_at = s.column_optional_text(6);
  return t;
}

}  // namespace

TokenStore::TokenStore(storage::Database& db) : db_(db) {
  refresh_cache();
}

void TokenStore::refresh_cache() {
  // Stored while the store's lock is held: a create or revoke (which refresh too) cannot land
  // between this read and its store, so an older snapshot never replaces a newer one.
  db_.with([&](storage::Database& db) {
    auto cache = std::make_shared<Cache>();
    auto s = db.prepare(std::string("SELECT ") + kColumns +
                        ", secret_hash FROM tokens WHERE revoked_at IS NULL");
    while (s.step()) (*cache)[s.column_text(7)] = read_row(s);
    cache_.store(std::move(cache), std::memory_order_release);
  });
}

std::optional<TokenInfo> TokenStore::authenticate_cached(const std::string& secret) const {
  if (secret.rfind(kSecretPrefix, 0) != 0) return std::nullopt;
  const auto cache = cache_.load(std::memory_order_acquire);
  const auto it = cache->find(sha256_hex(secret));
  if (it == cache->end()) return std::nullopt;
  return it->second;
}

NewToken TokenStore::create(const std::string& name, Role role, std::optional<int64_t> created_by) {
  NewToken out;
  out.secret = std::string(kSecretPrefix) + random_hex(24);
  out.info.name = name;
  out.info.role = role;
  out.info.prefix = out.secret.substr(0, 12);
  out.info.created_at = utc_now_iso8601();
  out.info.created_by = created_by;
  out.info.id = db_.with([&](storage::Database& db) {
    auto s = db.prepare(
        "INSERT INTO tokens(name, role, secret_hash, prefix, created_at, created_by) "
        "VALUES(?,?,?,?,?,?)");
    s.bind(1, name).bind(2, role_name(role)).bind(3, sha256_hex(out.secret));
    s.bind(4, out.info.prefix).bind(5, out.info.created_at);
    if (created_by)
      s.bind(6, *created_by);
    else
      s.bind_null(6);
    s.run();
    return db.last_insert_rowid();
  });
  refresh_cache();
  return out;
}

std::optional<TokenInfo> TokenStore::authenticate(const std::string& secret) const {
  if (secret.rfind(kSecretPrefix, 0) != 0) return std::nullopt;
  const std::string hash = sha256_hex(secret);
  return db_.with([&](storage::Database& db) -> std::optional<TokenInfo> {
    auto s = db.prepare(std::string("SELECT ") + kColumns +
                        " FROM tokens WHERE secret_hash = ? AND revoked_at IS NULL");
    s.bind(1, hash);
    if (!s.step()) return std::nullopt;
    return read_row(s);
  });
}

std::vector<TokenInfo> TokenStore::list() const {
  return db_.with([&](storage::Database& db) {
    std::vector<TokenInfo> out;
    auto s = db.prepare(std::string("SELECT ") + kColumns + " FROM tokens ORDER BY id");
    while (s.step()) out.push_back(read_row(s));
    return out;
  });
}

std::optional<TokenInfo> TokenStore::find(int64_t id) const {
  return db_.with([&](storage::Database& db) -> std::optional<TokenInfo> {
    auto s = db.prepare(std::string("SELECT ") + kColumns + " FROM tokens WHERE id = ?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return read_row(s);
  });
}

TokenStore::Revoked TokenStore::revoke(int64_t id) {
  // One transaction that locks out every other revoke, also from another craniod on a shared
  // PostgreSQL store, where READ COMMITTED would let two revokes each count two admins.
  const Revoked result = db_.transaction([&](storage::Database& db) {
    if (db.dialect() == storage::Dialect::kPostgres)
      db.exec("LOCK TABLE tokens IN SHARE ROW EXCLUSIVE MODE");
    db.prepare(
          "UPDATE tokens SET revoked_at = ? WHERE id = ? AND revoked_at IS NULL AND (role <> "
          "'admin' OR (SELECT COUNT(*) FROM tokens WHERE role = 'admin' AND revoked_at IS NULL) > "
          "1)")
        .bind(1, utc_now_iso8601())
        .bind(2, id)
        .run();
    if (db.changes() > 0) return Revoked::kYes;
    auto s = db.prepare("SELECT revoked_at IS NULL FROM tokens WHERE id = ?");
    s.bind(1, id);
    return s.step() && s.column_int64(0) == 1 ? Revoked::kLastAdmin : Revoked::kWasNotActive;
  });
  refresh_cache();
  return result;
}

int64_t TokenStore::count_active_admins() const {
  return db_.with([&](storage::Database& db) {
    auto s = db.prepare("SELECT COUNT(*) FROM tokens WHERE role = 'admin' AND revoked_at IS NULL");
    return s.step() ? s.column_int64(0) : 0;
  });
}

}  // namespace cranio::auth
