// Creates, arms, starts and stops sessions; enforces one live session per work cell (one
// robot) and that a fault blocks new sessions until acknowledged. Called from REST threads.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "http/types.h"
#include "plugin_host/plugin_host.h"
#include "session/live_session.h"
#include "session/session_store.h"
#include "storage/blob_store.h"
#include "storage/database.h"

namespace cranio::server {

class SessionManager {
 public:
  SessionManager(storage::Database& db, storage::BlobStore& blobs, plugins::PluginHost& plugins,
                 std::filesystem::path data_dir, const std::string& urdf_file);
  ~SessionManager();  // aborts what still runs

  // Validates the request (ApiError 422 naming the field), stores the session and arms it.
  // Returns the stored session (state "armed") plus "warnings".
  json create(const json& body, std::optional<int64_t> token_id);
  // start | pause | resume | abort | acknowledge. ApiError 404 / 409 when not possible now.
  json command(int64_t id, const std::string& what);
  // Every live session: e-stopped within one control cycle. Returns what was stopped.
  json estop();

  session::SessionStore& store() { return store_; }
  // The live session with this id, or null if it is not live (ended or unknown).
  std::shared_ptr<session::LiveSession> live(int64_t id);

 private:
  void reap();  // drops ended sessions (never from their own pump thread)

  storage::Database& db_;
  storage::BlobStore& blobs_;
  plugins::PluginHost& plugins_;
  std::filesystem::path recordings_dir_;
  std::vector<double> joint_limit_rad_;
  session::SessionStore store_;
  std::mutex mutex_;
  std::map<int64_t, std::shared_ptr<session::LiveSession>> sessions_;
  std::vector<std::shared_ptr<session::LiveSession>> ended_;
};

}  // namespace cranio::server
