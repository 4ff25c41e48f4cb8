// Creates, arms, starts and stops sessions; enforces one live session per work cell (one
// robot) and that a fault blocks new sessions until acknowledged. Called from REST workers.
//
// The e-stop path takes no lock: estop() bumps an e-stop generation (an arming session sees it
// when its hardware has started) and latches every session in a snapshot published with an
// atomic shared_ptr. Arming — which may wait seconds for a real robot — runs with no lock
// held. A janitor thread closes the records of sessions e-stopped before they started.
#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "cell_description.h"
#include "http/types.h"
#include "model_cache.h"
#include "plugin_host/plugin_host.h"
#include "session/live_session.h"
#include "session/navigation_feed.h"
#include "session/session_store.h"
#include "storage/blob_store.h"
#include "storage/database.h"
#include "store/catalog_store.h"
#include "store/robot_lease.h"

namespace cranio::server {

class SessionManager {
 public:
  SessionManager(storage::Database& db, storage::BlobStore& blobs, plugins::PluginHost& plugins,
                 ModelCache& models, CatalogStore& catalog, std::filesystem::path data_dir,
                 CellDescription cell, const RobotLease* robot_lease);
  ~SessionManager();  // aborts what still runs

  struct Caller {
    std::optional<int64_t> token_id;
    bool admin = false;
  };
  struct Created {
    json session;                        // the stored session (state "armed") plus "warnings"
    std::vector<std::string> overrides;  // to be audited as "session.override"
  };
  // Validates the request (422 naming the field), stores the session and arms it; 409 when the
  // robot is busy, faulted or e-stopped while arming; 503 without a robot description.
  Created create(const json& body, const Caller& caller);
  // start | pause | resume | abort | acknowledge. ApiError 404 / 409 when not possible now.
  json command(int64_t id, const std::string& what);
  // Lock-free: every live or arming session e-stopped within one control cycle. Returns what
  // was stopped, with the cycle in flight and the time it took.
  json estop();
  // SIGTERM: stops every session now (a running one with the reason "craniod is stopping"),
  // then waits up to `wait` for their records to be written.
  void shutdown(std::chrono::milliseconds wait);

  // Sessions created from now on tell `feed` (may be null) what they do; see
  // session/navigation_feed.h. Call before serving requests.
  void set_navigation_feed(std::shared_ptr<session::NavigationFeed> feed) {
    navigation_ = std::move(feed);
  }

  session::SessionStore& store() { return store_; }
  const CellDescription& cell() const { return cell_; }
  // The live session with this id, or null if it is not live (ended or unknown).
  std::shared_ptr<session::LiveSession> live(int64_t id);

 private:
  using Snapshot = std::vector<std::shared_ptr<session::LiveSession>>;
  session::SessionSources load_sources(const session::SessionRequest& request);
  void reserve_robot();  // throws 409; sets arming_
  void arm(session::LiveSession& live, uint64_t generation);
  // Hands the hardware the plugin-neutral cell context: the model, the window, the robot.
  // tool_twist_rad turns the first tool pose about the tool axis (session/tool_twist_setup.h).
  void set_cell(plugins::PluginInstance& hardware, const Eigen::Isometry3d& T_base_model,
                const session::SessionSources& sources, double tool_twist_rad);
  static Eigen::Isometry3d believed_pose(const session::SessionRequest& request,
                                         const session::SessionSources& sources);
  void publish();  // mutex_ held: the e-stop's snapshot of sessions_
  void reap();     // mutex_ held: drops ended sessions
  void janitor();

  storage::Database& db_;
  storage::BlobStore& blobs_;
  plugins::PluginHost& plugins_;
  ModelCache& models_;
  CatalogStore& catalog_;
  std::filesystem::path recordings_dir_;
  CellDescription cell_;
  const RobotLease* robot_lease_;  // this craniod's robot in the store (store/robot_lease.h)
  session::SessionStore store_;
  std::shared_ptr<session::NavigationFeed> navigation_;
  std::mutex mutex_;  // sessions_, ended_, arming_ — never taken by estop()
  std::map<int64_t, std::shared_ptr<session::LiveSession>> sessions_;
  std::vector<std::shared_ptr<session::LiveSession>> ended_;
  bool arming_ = false;
  std::atomic<std::shared_ptr<const Snapshot>> snapshot_;
  std::atomic<uint64_t> estop_generation_{0};
  std::atomic<bool> stopping_{false};
  std::thread janitor_thread_;
};

}  // namespace cranio::server
