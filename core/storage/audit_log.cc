#include "storage/audit_log.h"

#include "util/clock.h"

namespace cranio::storage {

AuditEntry AuditLog::append(std::optional<int64_t> token_id, const std::string& actor,
                            const std::string& action, const std::string& target,
                            const std::string& outcome, const std::string& details_json) {
  AuditEntry e{0, utc_now_iso8601(), token_id, actor, action, target, outcome, details_json};
  e.id = db_.with([&](Database& db) {
    auto s = db.prepare(
        "INSERT INTO audit(at, token_id, actor, action, target, outcome, details) "
        "VALUES(?,?,?,?,?,?,?)");
    s.bind(1, e.at);
    if (token_id)
      s.bind(2, *token_id);
    else
      s.bind_null(2);
    s.bind(3, actor).bind(4, action).bind(5, target).bind(6, outcome).bind(7, details_json);
    s.run();
    return db.last_insert_rowid();
  });
  if (observer_) observer_(e);
  return e;
}

std::vector<AuditEntry> AuditLog::list(int limit, std::optional<int64_t> before_id) const {
  return db_.with([&](Database& db) {
    auto s = db.prepare(
        "SELECT id, at, token_id, actor, action, target, outcome, details FROM audit "
        "WHERE id < ? ORDER BY id DESC LIMIT ?");
    s.bind(1, before_id.value_or(INT64_MAX)).bind(2, static_cast<int64_t>(limit));
    std::vector<AuditEntry> out;
    while (s.step()) {
      AuditEntry e;
      e.id = s.column_int64(0);
      e.at = s.column_text(1);
      if (!s.column_is_null(2)) e.token_id = s.column_int64(2);
      e.actor = s.column_text(3);
      e.action = s.column_text(4);
      e.target = s.column_text(5);
      e.outcome = s.column_text(6);
      e.details = s.column_text(7);
      out.push_back(std::move(e));
    }
    return out;
  });
}

}  // namespace cranio::storage
