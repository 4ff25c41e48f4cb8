// The application: storage, auth, plugins and routes behind the HTTP layer.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>

#include "auth/token_store.h"
#include "config.h"
#include "http/dispatcher.h"
#include "http/event_hub.h"
#include "http/router.h"
#include "http/static_files.h"
#include "model_cache.h"
#include "plugin_host/plugin_host.h"
#include "services.h"
#include "session/session_manager.h"
#include "storage/audit_log.h"
#include "storage/blob_store.h"
#include "storage/database.h"

namespace cranio::server {

class App : public Dispatcher {
 public:
  // Opens (and migrates) storage and loads plugins. Throws storage::StorageError.
  explicit App(Config config);

  Response handle(const Request& req, const std::string& remote) override;
  UpgradeDecision upgrade(const Request& req, const std::string& remote) override;
  void log_transport_error(const std::string& remote, const std::string& what, int status) override;

  // First start: if no active admin token exists, creates one and returns its secret.
  std::optional<std::string> bootstrap_admin_token();
  // With --seed-phantom and no model stored yet: adds the phantom skull. Returns its id.
  std::optional<int64_t> seed_phantom_model();

  EventHub& hub() { return hub_; }
  const Config& config() const { return config_; }
  plugins::PluginHost& plugins() { return plugins_; }
  const Router& router() const { return router_; }

 private:
  // Resolves the token and checks the route's role; throws ApiError 401/403.
  void authorize(RequestContext& ctx, const Router::Route& route, const std::string& secret);
  Response route_request(const Request& req, RequestContext& ctx);

  Config config_;
  std::chrono::steady_clock::time_point started_;
  storage::Database db_;
  storage::BlobStore blobs_;
  auth::TokenStore tokens_;
  storage::AuditLog audit_;
  plugins::PluginHost plugins_;
  ModelCache models_;
  SessionManager sessions_;  // after plugins_: its sessions end before the plugins unload
  StaticFiles static_files_;
  EventHub hub_;
  Router router_;
  Services services_;
  std::atomic<uint64_t> request_counter_{0};
};

}  // namespace cranio::server
