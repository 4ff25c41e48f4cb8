// Sessions and their events in SQLite. Used by the REST threads and each session's telemetry
// pump, never by a control thread. A session row outlives the process: at start-up, rows a
// stopped server left moving (running … retracting) are closed as faults (to be acknowledged),
// rows left armed or created as aborted, each with the reason.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "storage/database.h"

namespace cranio::session {

using nlohmann::json;

// created → armed → running ⇄ paused → breakthrough → residual → retracting → done,
// plus aborted and fault (left only through an acknowledge, to aborted).
bool is_live_state(const std::string& state);

struct SessionEvent {
  int64_t id = 0;
  double time_s = 0;
  int64_t cycle = 0;
  std::string type;
  json details = json::object();
  std::string at;
};

class SessionStore {
 public:
  // The sessions of robot `robot_id` (faults and interrupted runs are per robot; listing and
  // reading see the whole store, every robot of a fleet).
  SessionStore(storage::Database& db, std::string robot_id)
      : db_(db), robot_id_(std::move(robot_id)) {}

  int64_t create(int64_t plan_id, std::optional<int64_t> registration_id, const json& config,
                 std::optional<int64_t> token_id);
  void set_state(int64_t id, const std::string& state, const std::string& reason = "");
  void set_started(int64_t id);
  // The end of a run: final state, reason, the hardware's truth, loop statistics, the file.
  void finish(int64_t id, const std::string& state, const std::string& reason, const json& truth,
              const json& stats, const std::string& recording_file);
  int64_t add_event(int64_t id, const SessionEvent& e);

  std::optional<json> get(int64_t id) const;  // the row as the API shows it
  std::vector<json> list(int limit, std::optional<int64_t> before_id) const;
  std::vector<SessionEvent> events(int64_t id, int64_t after_id = 0) const;
  std::optional<std::string> recording_file(int64_t id) const;
  // Ids of sessions in state fault (each blocks new sessions until acknowledged).
  std::vector<int64_t> unacknowledged_faults() const;
  // Start-up: closes rows a previous process left live (moving ones as faults). Returns how
  // many.
  int close_interrupted();

 private:
  storage::Database& db_;
  std::string robot_id_;
};

json event_json(const SessionEvent& e);

}  // namespace cranio::session
