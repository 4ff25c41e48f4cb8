// The application's parts, handed to each group of routes.
#pragma once

#include <chrono>
#include <functional>

#include "auth/token_store.h"
#include "config.h"
#include "http/event_hub.h"
#include "http/router.h"
#include "plugin_host/plugin_host.h"
#include "storage/audit_log.h"
#include "storage/blob_store.h"
#include "storage/database.h"

namespace cranio::server {

struct Services {
  const Config& config;
  storage::Database& db;
  storage::BlobStore& blobs;
  auth::TokenStore& tokens;
  storage::AuditLog& audit;
  plugins::PluginHost& plugins;
  EventHub& hub;
  std::chrono::steady_clock::time_point started;
  class ModelCache& models;
  class SessionManager& sessions;
  class CatalogStore& catalog;
  // Runs small bookkeeping off the calling thread (the e-stop's audit entry).
  std::function<void(std::function<void()>)> defer;
  // Closes every WebSocket opened with this token (it was revoked).
  std::function<void(int64_t)> close_sockets_of;

  // Stores bytes as a blob (file first, then its row) and returns the hash; `created` tells
  // whether it was new. The one way every route stores a blob.
  std::string put_blob(std::optional<int64_t> token_id, std::string_view bytes,
                       const std::string& media_type, bool* created = nullptr) const;

  // Records a successful change made through the API.
  void record(const RequestContext& ctx, const std::string& action, const std::string& target,
              const json& details = json::object()) const {
    audit.append(ctx.token_id(), ctx.actor(), action, target, "ok", details.dump());
  }
};

json audit_entry_json(const storage::AuditEntry& entry);

// Topics of /api/v1/events: whole audit entries for admins, "something changed" for all.
inline constexpr const char* kAuditTopic = "audit";
inline constexpr const char* kChangeTopic = "events";

// Imports a model file (or finds the one made from the same bytes and options) and stores
// it. Throws ApiError 422 for a file it cannot use. `created` tells whether it was new.
struct ModelUpload {
  std::string_view bytes;
  std::string file_name;
  std::string media_type;
  std::optional<std::string> unit;
  double iso_hu = 300.0;
  std::string series_uid;  // one DICOM series of several in a .zip
  // Merged into the model's stored metadata (e.g. {"phantom": {...}} for the built-in phantom,
  // which a simulator then mills analytically).
  json extra_info = json::object();
};
json create_model(Services& s, std::optional<int64_t> token_id, const std::string& actor,
                  const ModelUpload& upload, bool* created);

void register_system_routes(Router& router, Services& s);
void register_token_routes(Router& router, Services& s);
void register_plugin_routes(Router& router, Services& s);
void register_audit_routes(Router& router, Services& s);
void register_blob_routes(Router& router, Services& s);
void register_event_stream(Router& router, Services& s);
void register_model_routes(Router& router, Services& s);
void register_plan_routes(Router& router, Services& s);
void register_session_routes(Router& router, Services& s);
void register_registration_routes(Router& router, Services& s);

}  // namespace cranio::server
