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
  };
  return kAll;
}

}  // namespace cranio::storage
