// API tokens. Only a SHA-256 of each secret is stored: secrets are 192 random bits, so a
// plain hash is as strong as a slow KDF here and keeps authentication to one indexed lookup.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "auth/roles.h"
#include "storage/database.h"

namespace cranio::auth {

struct TokenInfo {
  int64_t id = 0;
  std::string name;
  Role role = Role::kViewer;
  std::string prefix;  // first characters of the secret, to recognise a token in lists
  std::string created_at;
  std::optional<int64_t> created_by;
  std::optional<std::string> revoked_at;
};

struct NewToken {
  TokenInfo info;
  std::string secret;  // shown once, never stored
};

class TokenStore {
 public:
  // Loads the active tokens into memory (see authenticate_cached).
  explicit TokenStore(storage::Database& db);

  NewToken create(const std::string& name, Role role, std::optional<int64_t> created_by);
  // The active (not revoked) token with this secret, from the database.
  std::optional<TokenInfo> authenticate(const std::string& secret) const;
  // The same from memory: no database, no lock (an atomic snapshot, refreshed whenever this
  // process creates or revokes a token, and by the robot lease's thread every 2 s). The e-stop
  // authenticates with it, so that a busy database can never delay it.
  std::optional<TokenInfo> authenticate_cached(const std::string& secret) const;
  // Reloads that snapshot from the store (other craniods of a fleet create and revoke too).
  void refresh_cache();
  std::vector<TokenInfo> list() const;
  std::optional<TokenInfo> find(int64_t id) const;
  enum class Revoked { kYes, kWasNotActive, kLastAdmin };
  // In one statement of a transaction that excludes other revokes (across a fleet's craniods
  // too), so that two admins revoking each other cannot both succeed: the last active admin
  // token is never revoked.
  Revoked revoke(int64_t id);
  int64_t count_active_admins() const;

  static constexpr const char* kSecretPrefix = "cranio_";

 private:
  using Cache = std::unordered_map<std::string, TokenInfo>;  // by secret hash
  storage::Database& db_;
  std::atomic<std::shared_ptr<const Cache>> cache_;
};

}  // namespace cranio::auth
