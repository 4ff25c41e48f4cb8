#include "session/session_store.h"

#include <set>

#include "util/clock.h"

namespace cranio::session {

bool is_live_state(const std::string& state) {
  static const std::set<std::string> kLive = {"created",      "armed",    "running",   "paused",
                                              "breakthrough", "residual", "retracting"};
  return kLive.count(state) > 0;
}

namespace {

constexpr const char* kColumns =
    "id, plan_id, registration_id, config, state, reason, truth, stats, recording_file, "
    "created_at, started_at, ended_at, robot_id";

json parse_or_null(const std::optional<std::string>& text) {
  if (!text || text->empty()) return nullptr;
  json j = json::parse(*text, nullptr, false);
  return j.is_discarded() ? json(nullptr) : j;
}

json row_json(const storage::Statement& st) {
  const int64_t id = st.column_int64(0);
  const std::string base = "/api/v1/sessions/" + std::to_string(id);
  const auto recording = st.column_optional_text(8);
  return {{"id", id},
          {"plan_id", st.column_int64(1)},
          {"registration_id", st.column_is_null(2) ? json(nullptr) : json(st.column_int64(2))},
          {"config", parse_or_null(st.column_optional_text(3))},
          {"state", st.column_text(4)},
          {"reason", st.column_optional_text(5).value_or("")},
          {"truth", parse_or_null(st.column_optional_text(6))},
          {"stats", parse_or_null(st.column_optional_text(7))},
          {"has_recording", recording.has_value()},
          {"created_at", st.column_text(9)},
          {"started_at", st.column_optional_text(10).value_or("")},
          {"ended_at", st.column_optional_text(11).value_or("")},
          {"robot_id", st.column_text(12)},
          {"href", base},
          {"live_href", base + "/live"},
          {"events_href", base + "/events"},
          {"recording_href", base + "/recording"}};
}

}  // namespace

json event_json(const SessionEvent& e) {
  return {{"id", e.id},     {"time_s", e.time_s},   {"cycle", e.cycle},
          {"type", e.type}, {"details", e.details}, {"at", e.at}};
}

int64_t SessionStore::create(int64_t plan_id, std::optional<int64_t> registration_id,
                             const json& config, std::optional<int64_t> token_id) {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare(
        "INSERT INTO sessions (plan_id, registration_id, config, state, created_at, created_by, "
        "robot_id) VALUES (?, ?, ?, 'created', ?, ?, ?)");
    st.bind(1, plan_id);
    if (registration_id)
      st.bind(2, *registration_id);
    else
      st.bind_null(2);
    st.bind(3, config.dump());
    st.bind(4, utc_now_iso8601());
    if (token_id)
      st.bind(5, *token_id);
    else
      st.bind_null(5);
    st.bind(6, robot_id_);
    st.run();
    return db.last_insert_rowid();
  });
}

void SessionStore::set_state(int64_t id, const std::string& state, const std::string& reason) {
  db_.with([&](storage::Database& db) {
    auto st = db.prepare("UPDATE sessions SET state = ?, reason = ? WHERE id = ?");
    st.bind(1, state).bind(2, reason).bind(3, id);
    st.run();
  });
}

void SessionStore::set_started(int64_t id) {
  db_.with([&](storage::Database& db) {
    auto st = db.prepare("UPDATE sessions SET started_at = ? WHERE id = ?");
    st.bind(1, utc_now_iso8601()).bind(2, id);
    st.run();
  });
}

void SessionStore::finish(int64_t id, const std::string& state, const std::string& reason,
                          const json& truth, const json& stats, const std::string& recording_file) {
  db_.with([&](storage::Database& db) {
    auto st = db.prepare(
        "UPDATE sessions SET state = ?, reason = ?, truth = ?, stats = ?, recording_file = ?, "
        "ended_at = ? WHERE id = ?");
    st.bind(1, state).bind(2, reason);
    if (truth.is_null())
      st.bind_null(3);
    else
      st.bind(3, truth.dump());
    st.bind(4, stats.dump());
    if (recording_file.empty())
      st.bind_null(5);
    else
      st.bind(5, recording_file);
    st.bind(6, utc_now_iso8601()).bind(7, id);
    st.run();
  });
}

int64_t SessionStore::add_event(int64_t id, const SessionEvent& e) {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare(
        "INSERT INTO session_events (session_id, time_s, cycle, type, details, at) "
        "VALUES (?, ?, ?, ?, ?, ?)");
    st.bind(1, id).bind(2, e.time_s).bind(3, e.cycle).bind(4, e.type);
    st.bind(5, e.details.dump(-1, ' ', false, json::error_handler_t::replace));
    st.bind(6, e.at.empty() ? utc_now_iso8601() : e.at);
    st.run();
    return db.last_insert_rowid();
  });
}

std::optional<json> SessionStore::get(int64_t id) const {
  return db_.with([&](storage::Database& db) -> std::optional<json> {
    // (Built with append: g++ 12 misreads the operator+ chain with precompiled headers as
    // an out-of-bounds memcpy, -Warray-bounds.)
    std::string sql = "SELECT ";
    sql.append(kColumns).append(" FROM sessions WHERE id = ?");
    auto st = db.prepare(sql);
    st.bind(1, id);
    if (!st.step()) return std::nullopt;
    return row_json(st);
  });
}

std::vector<json> SessionStore::list(int limit, std::optional<int64_t> before_id) const {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare(std::string("SELECT ") + kColumns +
                         " FROM sessions WHERE id < ? ORDER BY id DESC LIMIT ?");
    st.bind(1, before_id.value_or(INT64_MAX)).bind(2, int64_t{limit});
    std::vector<json> out;
    while (st.step()) out.push_back(row_json(st));
    return out;
  });
}

std::vector<SessionEvent> SessionStore::events(int64_t id, int64_t after_id) const {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare(
        "SELECT id, time_s, cycle, type, details, at FROM session_events "
        "WHERE session_id = ? AND id > ? ORDER BY id");
    st.bind(1, id).bind(2, after_id);
    std::vector<SessionEvent> out;
    while (st.step())
      out.push_back({st.column_int64(0), st.column_double(1), st.column_int64(2), st.column_text(3),
                     parse_or_null(st.column_text(4)), st.column_text(5)});
    return out;
  });
}

std::optional<std::string> SessionStore::recording_file(int64_t id) const {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare("SELECT recording_file FROM sessions WHERE id = ?");
    st.bind(1, id);
    return st.step() ? st.column_optional_text(0) : std::nullopt;
  });
}

std::vector<int64_t> SessionStore::unacknowledged_faults() const {
  return db_.with([&](storage::Database& db) {
    // '' : sessions stored before robots had ids (schema 4) are this robot's.
    auto st = db.prepare(
        "SELECT id FROM sessions WHERE state = 'fault' AND robot_id IN (?, '') ORDER BY id");
    st.bind(1, robot_id_);
    std::vector<int64_t> out;
    while (st.step()) out.push_back(st.column_int64(0));
    return out;
  });
}

int SessionStore::close_interrupted() {
  return db_.with([&](storage::Database& db) {
    const std::string now = utc_now_iso8601();
    // The robot may have been moving: a fault, which blocks new sessions until someone has
    // checked the patient and the cell and acknowledged it.
    auto moving = db.prepare(
        "UPDATE sessions SET reason = 'craniod stopped (crash, kill or power loss) while the "
        "session was ' || state || ': check the patient and the robot, then acknowledge', "
        "state = 'fault', ended_at = ? WHERE robot_id IN (?, '') AND state IN ('running', "
        "'paused', 'breakthrough', 'residual', 'retracting')");
    moving.bind(1, now).bind(2, robot_id_);
    moving.run();
    int changed = db.changes();
    auto idle = db.prepare(
        "UPDATE sessions SET reason = 'the server stopped while the session was ' || state, "
        "state = 'aborted', ended_at = ? WHERE robot_id IN (?, '') AND state IN ('created', "
        "'armed')");
    idle.bind(1, now).bind(2, robot_id_);
    idle.run();
    return changed + db.changes();
  });
}

}  // namespace cranio::session
