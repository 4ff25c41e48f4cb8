// The application: storage, auth, plugins and routes behind the HTTP layer.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>

#include "auth/token_store.h"
#include "cell_description.h"
#include "config.h"
#include "data_dir_lock.h"
#include "http/dispatcher.h"
#include "http/event_hub.h"
#include "http/router.h"
#include "http/static_files.h"
#include "http/worker_pool.h"
#include "model_cache.h"
#include "plugin_host/plugin_host.h"
#include "services.h"
#include "session/session_manager.h"
#include "storage/audit_log.h"
#include "storage/blob_store.h"
#include "storage/database.h"
#include "store/catalog_store.h"
#include "store/robot_lease.h"

namespace cranio::server {

class App : public Dispatcher {
 public:
  // Opens (and migrates) storage and loads plugins. Throws storage::StorageError.
  explicit App(Config config);
  ~App() override;

  void handle(std::shared_ptr<const Request> req, const std::string& remote, Done done) override;
  Admission admit(const Request& header, const std::string& remote) override;
  void upgrade(std::shared_ptr<const Request> req, const std::string& remote,
               UpgradeDone done) override;
  void attach(std::function<void()> job) override;
  void log_transport_error(const std::string& remote, const std::string& what, int status) override;

  // First start: if no active admin token exists, creates one and returns its secret.
  std::optional<std::string> bootstrap_admin_token();
  // With --seed-phantom and no model stored yet: adds the phantom skull. Returns its id.
  std::optional<int64_t> seed_phantom_model();

  EventHub& hub() { return hub_; }
  const Config& config() const { return config_; }
  plugins::PluginHost& plugins() { return plugins_; }
  const Router& router() const { return router_; }
  SessionManager& sessions() { return sessions_; }
  // Where the case store is (file, or URL without its password) and this craniod's robot.
  const std::string& store_location() const { return db_->location(); }
  const std::string& robot_id() const { return robot_lease_.robot_id(); }

 private:
  // Resolves the token and checks the route's role; throws ApiError 401/403. An inline route
  // is checked from memory only (no database, no audit write on this thread).
  void authorize(RequestContext& ctx, const Router::Route& route, const std::string& secret);
  Response route_request(const Request& req, RequestContext& ctx);
  // The whole answer to one request: routing, auth, the handler, the error envelope, the log.
  Response respond(const Request& req, const std::string& remote, bool inline_route);
  UpgradeDecision decide_upgrade(const Request& req, const std::string& remote);
  // The 401/403/404/405 of admit(), from memory; nullopt when the request may proceed.
  std::optional<ApiError> screen(const Request& header, const std::string& path,
                                 const Router::Route** route);
  // A log line written by a worker, never by the I/O thread (the log takes a lock and writes
  // to a pipe). Dropped, and counted, when the workers are saturated.
  void log_off_io_thread(std::function<void()> write);
  std::atomic<uint64_t> dropped_log_lines_{0};
  // WebSockets by the token that opened them: revoking the token closes them.
  void remember_socket(int64_t token_id, const std::shared_ptr<WebSocketSession>& ws);
  void close_sockets_of(int64_t token_id);
  std::mutex sockets_mutex_;
  std::multimap<int64_t, std::weak_ptr<WebSocketSession>> sockets_by_token_;

  Config config_;
  std::chrono::steady_clock::time_point started_;
  DataDirLock data_lock_;  // first: nothing touches the folder before it is ours
  std::unique_ptr<storage::Database> db_;
  storage::BlobStore blobs_;
  auth::TokenStore tokens_;
  storage::AuditLog audit_;
  // After tokens_ (its thread refreshes their cache), before sessions_ (they close this robot's
  // interrupted runs only once it is ours).
  RobotLease robot_lease_;
  plugins::PluginHost plugins_;
  ModelCache models_;
  CatalogStore catalog_;
  SessionManager sessions_;  // after plugins_: its sessions end before the plugins unload
  StaticFiles static_files_;
  EventHub hub_;
  Router router_;
  Services services_;
  std::atomic<uint64_t> request_counter_{0};
  WorkerPool workers_;  // last: destroyed first, so no job outlives what it uses
};

}  // namespace cranio::server
