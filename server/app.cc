#include "app.h"

#include <fstream>

#include "geometry/mesh_io.h"
#include "http/url.h"
#include "http/websocket_session.h"
#include "log.h"
#include "phantom/phantom_skull.h"
#include "util/coded_error.h"

namespace cranio::server {
namespace {

std::string bearer_token(const Request& req) {
  const std::string value(req[http::field::authorization]);
  static constexpr std::string_view kPrefix = "Bearer ";
  if (value.size() > kPrefix.size() && beast::iequals(value.substr(0, kPrefix.size()), kPrefix))
    return value.substr(kPrefix.size());
  return "";
}

bool is_mutation(http::verb v) {
  return v != http::verb::get && v != http::verb::head && v != http::verb::options;
}

// The configured robot id, else the data folder's (written on first start with the host's
// name, so that renaming the host keeps this robot's faults and runs its own).
std::string robot_id_of(const Config& c) {
  if (!c.robot_id.empty()) return c.robot_id;
  const auto file = c.data_dir / "robot-id";
  std::ifstream in(file);
  std::string id;
  if (in && std::getline(in, id) && valid_robot_id(id)) return id;
  if (in)
    throw std::runtime_error(file.string() + " does not hold a valid robot id: fix or remove it");
  id = default_robot_id();
  std::filesystem::create_directories(c.data_dir);
  std::ofstream(file) << id << "\n";
  return id;
}

}  // namespace

App::~App() {
  robot_lease_.set_fence(nullptr);  // sessions_ goes before robot_lease_
}

App::App(Config config)
    : config_(std::move(config)),
      started_(std::chrono::steady_clock::now()),
      data_lock_(config_.data_dir),
      db_(storage::Database::open(
          config_.database.empty() ? (config_.data_dir / "cranio.db").string() : config_.database)),
      blobs_(config_.blob_dir.empty() ? config_.data_dir / "blobs" : config_.blob_dir),
      tokens_(*db_),
      audit_(*db_),
      // A token made by another craniod of the fleet must work for this one's e-stop, which
      // authenticates from memory: the cache follows the store at every lease renewal.
      robot_lease_(*db_, robot_id_of(config_), [this] { tokens_.refresh_cache(); }),
      plugins_(config_.data_dir),
      models_(blobs_, 4),
      catalog_(*db_),
      sessions_(*db_, blobs_, plugins_, models_, catalog_, config_.data_dir,
                load_cell_description(config_.cell_dir), &robot_lease_),
      static_files_(config_.web_root),
      services_{config_,
                *db_,
                blobs_,
                tokens_,
                audit_,
                plugins_,
                hub_,
                started_,
                models_,
                sessions_,
                catalog_,
                [this](std::function<void()> job) { workers_.post_urgent(std::move(job)); },
                [this](int64_t token_id) { close_sockets_of(token_id); }},
      workers_(config_.workers, static_cast<size_t>(config_.max_queued_requests)) {
  for (const auto& dir : config_.plugin_dirs) plugins_.load_folder(dir);
  // Lost the robot's lease (the store unreachable for 10 s, or another craniod took it):
  // whatever runs stops, as with the e-stop button.
  robot_lease_.set_fence([this](const std::string& why) {
    log::error("robot_lease.fence", {{"reason", why}, {"stopped", sessions_.estop()}});
  });
  // The audit trail is for admins (as GET /audit is); everyone else hears that something
  // changed, not who did it or with what.
  audit_.set_observer([this](const storage::AuditEntry& e) {
    hub_.publish(kAuditTopic, {{"type", "audit"}, {"entry", audit_entry_json(e)}});
    if (e.outcome == "ok")
      hub_.publish(kChangeTopic,
                   {{"type", "change"}, {"action", e.action}, {"target", e.target}, {"at", e.at}});
  });
  register_system_routes(router_, services_);
  register_token_routes(router_, services_);
  register_plugin_routes(router_, services_);
  register_audit_routes(router_, services_);
  register_blob_routes(router_, services_);
  register_event_stream(router_, services_);
  register_model_routes(router_, services_);
  register_plan_routes(router_, services_);
  register_session_routes(router_, services_);
  register_registration_routes(router_, services_);
  if (!config_.web_root.empty() && !static_files_.enabled())
    log::warn("static.disabled",
              {{"web_root", config_.web_root.string()}, {"reason", "folder does not exist"}});
}

std::optional<std::string> App::bootstrap_admin_token() {
  if (tokens_.count_active_admins() > 0) return std::nullopt;
  auto created = tokens_.create("admin", auth::Role::kAdmin, std::nullopt);
  audit_.append(std::nullopt, "system", "token.bootstrap",
                "token/" + std::to_string(created.info.id), "ok", json{{"role", "admin"}}.dump());
  return created.secret;
}

std::optional<int64_t> App::seed_phantom_model() {
  if (!config_.seed_phantom) return std::nullopt;
  if (catalog_.model_count() > 0) return std::nullopt;
  phantom::PhantomParams params;  // seed 1: the same skull on every machine
  const std::string stl = geometry::write_binary_stl(phantom::PhantomSkull(params).mesh());
  bool created = false;
  const json model = create_model(services_, std::nullopt, "system",
                                  {stl,
                                   "phantom-skull-seed1.stl",
                                   "model/stl",
                                   "mm",
                                   300.0,
                                   "",
                                   {{"phantom", {{"kind", "ellipsoid"}, {"seed", params.seed}}}}},
                                  &created);
  log::info("model.seeded", {{"id", model["id"]}, {"name", model["name"]}});
  return model["id"].get<int64_t>();
}

void App::authorize(RequestContext& ctx, const Router::Route& route, const std::string& secret) {
  if (!secret.empty()) {
    auto token =
        route.inline_io ? tokens_.authenticate_cached(secret) : tokens_.authenticate(secret);
    if (!token)
      throw ApiError(http::status::unauthorized, "unauthorized",
                     "the token is not valid (unknown or revoked)");
    ctx.set_token(std::move(token));
  }
  if (!route.min_role) return;
  if (!ctx.token())
    throw ApiError(http::status::unauthorized, "unauthorized",
                   "this route needs a token: send 'Authorization: Bearer <token>'");
  if (!auth::role_at_least(ctx.token()->role, *route.min_role)) {
    const std::string need(auth::role_name(*route.min_role));
    const std::string have(auth::role_name(ctx.token()->role));
    if (is_mutation(ctx.request().method()) && !route.inline_io)
      audit_.append(ctx.token_id(), ctx.actor(), "access.denied", ctx.path(), "denied",
                    json{{"method", std::string(ctx.request().method_string())},
                         {"needs", need},
                         {"has", have}}
                        .dump());
    throw ApiError(http::status::forbidden, "forbidden",
                   "this route needs role '" + need + "' or higher; the token has '" + have + "'",
                   {{"required_role", need}, {"role", have}});
  }
}

namespace {

bool is_api_path(const std::string& path) {
  return path == "/api" || path.rfind("/api/", 0) == 0;
}

}  // namespace

void App::handle(std::shared_ptr<const Request> req, const std::string& remote, Done done) {
  // The e-stop is answered here, on the I/O thread, ahead of whatever the workers are doing.
  if (auto target = parse_target(req->target()); target && is_api_path(target->path))
    if (router_.find_inline(req->method(), target->path)) return done(respond(*req, remote, true));
  const bool queued =
      workers_.try_post([this, req, remote, done] { done(respond(*req, remote, false)); });
  if (queued) return;
  log::warn("http.busy", {{"remote", remote}, {"target", std::string(req->target())}});
  Response res = error_response(http::status::service_unavailable, "busy",
                                "the server is busy: " + std::to_string(config_.workers) +
                                    " workers and " + std::to_string(config_.max_queued_requests) +
                                    " queued requests; retry shortly (the e-stop is never queued)",
                                json::object(), req->version(), req->keep_alive());
  res.set(http::field::retry_after, "1");
  done(std::move(res));
}

std::optional<ApiError> App::screen(const Request& header, const std::string& path,
                                    const Router::Route** route) {
  *route = router_.find(header.method(), path);
  if (!*route) {
    try {
      router_.match(header.method(), path);  // for the 404 or the 405 with its Allow list
    } catch (const ApiError& e) {
      return e;
    }
  }
  if (!(*route)->min_role) return std::nullopt;
  const std::string secret = bearer_token(header);
  if (secret.empty())
    return ApiError(http::status::unauthorized, "unauthorized",
                    "this route needs a token: send 'Authorization: Bearer <token>'");
  const auto token = tokens_.authenticate_cached(secret);
  if (!token)
    return ApiError(http::status::unauthorized, "unauthorized",
                    "the token is not valid (unknown or revoked)");
  if (!auth::role_at_least(token->role, *(*route)->min_role)) {
    const std::string need(auth::role_name(*(*route)->min_role));
    const std::string have(auth::role_name(token->role));
    if (is_mutation(header.method()))
      workers_.try_post([this, id = token->id, name = token->name, path, need, have,
                         method = std::string(header.method_string())] {
        audit_.append(id, name, "access.denied", path, "denied",
                      json{{"method", method}, {"needs", need}, {"has", have}}.dump());
      });
    return ApiError(http::status::forbidden, "forbidden",
                    "this route needs role '" + need + "' or higher; the token has '" + have + "'",
                    {{"required_role", need}, {"role", have}});
  }
  return std::nullopt;
}

Admission App::admit(const Request& header, const std::string& remote) {
  // Paths that are not API routes (the UI's files, a malformed target) take no body to speak
  // of; their answer (the file, a 400) comes from respond().
  constexpr uint64_t kNoBody = 64u << 10;
  Admission out{std::nullopt, kNoBody};
  const auto target = parse_target(header.target());
  if (!target || !is_api_path(target->path)) return out;
  const Router::Route* route = nullptr;
  if (auto refusal = screen(header, target->path, &route)) {
    Response res = error_response(refusal->status(), refusal->code(), refusal->what(),
                                  refusal->details(), header.version(), false);
    if (refusal->details().contains("allow"))
      res.set(http::field::allow, refusal->details()["allow"].get<std::string>());
    if (refusal->status() == http::status::unauthorized)
      res.set(http::field::www_authenticate, "Bearer");
    res.set(http::field::server, "craniod");
    log_off_io_thread([line = json{{"remote", remote},
                                   {"method", std::string(header.method_string())},
                                   {"path", target->path},
                                   {"status", res.result_int()},
                                   {"before_body", true}}] { log::info("http.request", line); });
    out.refusal = std::move(res);
    return out;
  }
  out.max_body_bytes = route->upload ? config_.max_body_bytes : config_.max_json_body_bytes;
  return out;
}

void App::log_off_io_thread(std::function<void()> write) {
  if (!workers_.try_post(std::move(write))) dropped_log_lines_.fetch_add(1);
}

void App::upgrade(std::shared_ptr<const Request> req, const std::string& remote, UpgradeDone done) {
  const bool queued =
      workers_.try_post([this, req, remote, done] { done(decide_upgrade(*req, remote)); });
  if (queued) return;
  UpgradeDecision busy;
  busy.refusal =
      error_response(http::status::service_unavailable, "busy", "the server is busy; retry shortly",
                     json::object(), req->version(), false);
  done(std::move(busy));
}

void App::attach(std::function<void()> job) {
  // A WebSocket already accepted must get its snapshot: past the queue's bound.
  workers_.post_urgent(std::move(job));
}

Response App::route_request(const Request& req, RequestContext& ctx) {
  if (!is_api_path(ctx.path())) return static_files_.serve(req, ctx.path());
  auto match = router_.match(req.method(), ctx.path());
  ctx.set_params(std::move(match.params));
  authorize(ctx, *match.route, bearer_token(req));
  Response res = match.route->handler(ctx);
  if (req.method() == http::verb::head) {
    const auto n = res.body().size();
    res.body().clear();
    res.content_length(n);
  }
  return res;
}

Response App::respond(const Request& req, const std::string& remote, bool inline_route) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string request_id = std::to_string(++request_counter_);
  // Until the target parses, only what precedes its query is logged: a query may hold a
  // secret (?access_token=…).
  const std::string_view raw = req.target();
  std::string path = std::string(raw.substr(0, std::min<size_t>(raw.find('?'), 256)));
  Response res;
  std::string actor = "anonymous";
  auto target = parse_target(req.target());
  try {
    if (!target)
      throw ApiError(http::status::bad_request, "bad_target",
                     "request target is malformed (bad %-escape, NUL byte or not a path)");
    path = target->path;
    RequestContext ctx(req, target->path, target->query, config_.max_json_body_bytes);
    ctx.set_request_id(request_id);
    try {
      res = route_request(req, ctx);
    } catch (...) {
      actor = ctx.actor();
      throw;
    }
    actor = ctx.actor();
  } catch (const ApiError& e) {
    res = error_response(e.status(), e.code(), e.what(), e.details(), req.version(),
                         req.keep_alive());
    if (e.status() == http::status::method_not_allowed && e.details().contains("allow"))
      res.set(http::field::allow, e.details()["allow"].get<std::string>());
    if (e.status() == http::status::unauthorized) res.set(http::field::www_authenticate, "Bearer");
  } catch (const CodedError& e) {
    // A refusal from core (a plan or an import that cannot be made): the caller's input.
    res = error_response(http::status::unprocessable_entity, e.code(), e.what(), e.details(),
                         req.version(), req.keep_alive());
  } catch (const storage::StorageError& e) {
    log::error("storage.error", {{"request_id", request_id}, {"reason", e.what()}});
    res = error_response(http::status::internal_server_error, "storage_error",
                         "the database or blob store failed; nothing was changed", json::object(),
                         req.version(), false);
  } catch (const std::exception& e) {
    log::error("http.handler_error", {{"request_id", request_id}, {"reason", e.what()}});
    res = error_response(http::status::internal_server_error, "internal",
                         std::string("internal error: ") + e.what(), json::object(), req.version(),
                         false);
  }
  res.set(http::field::server, "craniod");
  res.set("X-Request-Id", request_id);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  json line = {{"request_id", request_id},
               {"remote", remote},
               {"method", std::string(req.method_string())},
               {"path", path},
               {"status", res.result_int()},
               {"actor", actor},
               {"ms", std::round(ms * 100) / 100}};
  // The log takes a lock and writes to a pipe: not on the e-stop's thread.
  if (inline_route)
    workers_.post_urgent([line = std::move(line)] { log::info("http.request", line); });
  else
    log::info("http.request", std::move(line));
  return res;
}

UpgradeDecision App::decide_upgrade(const Request& req, const std::string& remote) {
  UpgradeDecision out;
  auto target = parse_target(req.target());
  try {
    if (!target)
      throw ApiError(http::status::bad_request, "bad_target", "request target is malformed");
    auto ctx = std::make_shared<RequestContext>(req, target->path, target->query,
                                                config_.max_json_body_bytes);
    auto match = router_.match_websocket(target->path);
    ctx->set_params(std::move(match.params));
    // Browsers cannot set headers on a WebSocket: accept the token as a query parameter too.
    std::string secret = bearer_token(req);
    if (secret.empty()) secret = ctx->query_param("access_token").value_or("");
    authorize(*ctx, *match.route, secret);
    const auto* route = match.route;
    log::info("ws.open", {{"remote", remote}, {"path", target->path}, {"actor", ctx->actor()}});
    out.attach = [this, route, ctx](const std::shared_ptr<WebSocketSession>& ws) {
      if (const auto id = ctx->token_id()) {
        remember_socket(*id, ws);
        // Revoked between the upgrade's check and now: close_sockets_of() ran before this
        // socket was known.
        const auto token = tokens_.find(*id);
        if (!token || token->revoked_at) return ws->close(websocket::close_code::policy_error);
      }
      route->ws_handler(*ctx, ws);
    };
  } catch (const ApiError& e) {
    out.refusal = error_response(e.status(), e.code(), e.what(), e.details(), req.version(), false);
    log::info("ws.refused", {{"remote", remote},
                             {"path", target ? target->path : std::string("?")},
                             {"status", static_cast<int>(e.status())}});
  } catch (const std::exception& e) {
    log::error("ws.upgrade_failed", {{"remote", remote}, {"reason", e.what()}});
    out.refusal = error_response(http::status::internal_server_error, "internal",
                                 std::string("internal error: ") + e.what(), json::object(),
                                 req.version(), false);
  }
  return out;
}

void App::remember_socket(int64_t token_id, const std::shared_ptr<WebSocketSession>& ws) {
  std::lock_guard lock(sockets_mutex_);
  std::erase_if(sockets_by_token_, [](const auto& entry) { return entry.second.expired(); });
  sockets_by_token_.emplace(token_id, ws);
}

void App::close_sockets_of(int64_t token_id) {
  std::vector<std::shared_ptr<WebSocketSession>> doomed;
  {
    std::lock_guard lock(sockets_mutex_);
    const auto [from, to] = sockets_by_token_.equal_range(token_id);
    for (auto it = from; it != to; ++it)
      if (auto ws = it->second.lock()) doomed.push_back(std::move(ws));
    sockets_by_token_.erase(from, to);
  }
  for (const auto& ws : doomed) ws->close(websocket::close_code::policy_error);
  if (!doomed.empty())
    log::info("ws.closed_revoked", {{"token_id", token_id}, {"sockets", doomed.size()}});
}

void App::log_transport_error(const std::string& remote, const std::string& what, int status) {
  log_off_io_thread([line = json{{"remote", remote}, {"status", status}, {"reason", what}}] {
    log::warn("http.rejected", line);
  });
}

}  // namespace cranio::server
