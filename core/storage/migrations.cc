// The schema's history. A released migration is never edited: add a new one.
#include "storage/database.h"

namespace cranio::storage {

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> kAll = {
      {1, "tokens, audit log, blobs",
       R"sql(
CREATE TABLE tokens (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL,
  role        TEXT NOT NULL CHECK (role IN ('viewer','planner','operator','admin')),
  secret_hash TEXT NOT NULL UNIQUE,
  prefix      TEXT NOT NULL,
  created_at  TEXT NOT NULL,
  created_by  INTEGER REFERENCES tokens(id),
  revoked_at  TEXT
);
CREATE TABLE audit (
  id        INTEGER PRIMARY KEY,
  at        TEXT NOT NULL,
  token_id  INTEGER REFERENCES tokens(id),
  actor     TEXT NOT NULL,
  action    TEXT NOT NULL,
  target    TEXT NOT NULL DEFAULT '',
  outcome   TEXT NOT NULL,
  details   TEXT NOT NULL DEFAULT '{}'
);
CREATE INDEX audit_by_action ON audit(action);
CREATE TABLE blobs (
  hash       TEXT PRIMARY KEY CHECK (length(hash) = 64),
  size_bytes INTEGER NOT NULL,
  media_type TEXT NOT NULL,
  created_at TEXT NOT NULL,
  created_by INTEGER REFERENCES tokens(id)
);
)sql"},
      {2, "models and plans",
       R"sql(
CREATE TABLE models (
  id             INTEGER PRIMARY KEY,
  name           TEXT NOT NULL,
  kind           TEXT NOT NULL CHECK (kind IN ('mesh','ct')),
  format         TEXT NOT NULL,
  source_hash    TEXT NOT NULL REFERENCES blobs(hash),
  import_options TEXT NOT NULL,
  mesh_hash      TEXT NOT NULL REFERENCES blobs(hash),
  info           TEXT NOT NULL,
  created_at     TEXT NOT NULL,
  created_by     INTEGER REFERENCES tokens(id),
  UNIQUE (source_hash, import_options)
);
CREATE TABLE plans (
  id          INTEGER PRIMARY KEY,
  model_id    INTEGER NOT NULL REFERENCES models(id),
  planner     TEXT NOT NULL,
  request     TEXT NOT NULL,
  summary     TEXT NOT NULL,
  result_hash TEXT NOT NULL REFERENCES blobs(hash),
  created_at  TEXT NOT NULL,
  created_by  INTEGER REFERENCES tokens(id)
);
CREATE INDEX plans_by_model ON plans(model_id);
)sql"},
      {3, "registrations, sessions and their events",
       R"sql(
CREATE TABLE registrations (
  id          INTEGER PRIMARY KEY,
  model_id    INTEGER NOT NULL REFERENCES models(id),
  cloud_hash  TEXT NOT NULL REFERENCES blobs(hash),
  request     TEXT NOT NULL,
  result      TEXT NOT NULL,
  created_at  TEXT NOT NULL,
  created_by  INTEGER REFERENCES tokens(id)
);
CREATE TABLE sessions (
  id              INTEGER PRIMARY KEY,
  plan_id         INTEGER NOT NULL REFERENCES plans(id),
  registration_id INTEGER REFERENCES registrations(id),
  config          TEXT NOT NULL,
  state           TEXT NOT NULL,
  reason          TEXT,
  truth           TEXT,
  stats           TEXT,
  recording_file  TEXT,
  created_at      TEXT NOT NULL,
  created_by      INTEGER REFERENCES tokens(id),
  started_at      TEXT,
  ended_at        TEXT
);
CREATE TABLE session_events (
  id         INTEGER PRIMARY KEY,
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  time_s     REAL NOT NULL,
  cycle      INTEGER NOT NULL,
  type       TEXT NOT NULL,
  details    TEXT NOT NULL,
  at         TEXT NOT NULL
);
CREATE INDEX session_events_by_session ON session_events(session_id, id);
)sql"},
      {4, "robots of a fleet: sessions by robot, one craniod per robot at a time",
       R"sql(
ALTER TABLE sessions ADD COLUMN robot_id TEXT NOT NULL DEFAULT '';
CREATE INDEX sessions_by_robot_state ON sessions(robot_id, state);
CREATE TABLE robot_leases (
  robot_id     TEXT PRIMARY KEY,
  holder       TEXT NOT NULL,
  acquired_at  TEXT NOT NULL,
  heartbeat_at TEXT NOT NULL
);
)sql"},
  };
  return kAll;
}

}  // namespace cranio::storage
