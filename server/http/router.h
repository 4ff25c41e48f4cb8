// Maps (method, path template) to handlers. Templates are literal segments and {name}
// parameters, e.g. "/api/v1/tokens/{id}". Each route states the least role it needs, or
// none for public routes.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "auth/roles.h"
#include "auth/token_store.h"
#include "http/types.h"

namespace cranio::server {

class WebSocketSession;

// Everything a handler may look at. Body parsing is on demand, so the JSON checks (content
// type, size, syntax) apply only to routes that read a JSON body.
class RequestContext {
 public:
  RequestContext(const Request& req, std::string path, std::map<std::string, std::string> query,
                 uint32_t max_json_body_bytes)
      : req_(req),
        path_(std::move(path)),
        query_(std::move(query)),
        max_json_body_bytes_(max_json_body_bytes) {}

  const Request& request() const { return req_; }
  const std::string& path() const { return path_; }
  const std::map<std::string, std::string>& query() const { return query_; }
  std::optional<std::string> query_param(const std::string& key) const;
  const std::string& param(const std::string& name) const;  // a {name} path parameter
  int64_t param_id(const std::string& name) const;          // 400 if not a positive integer

  // The body as a JSON object: 415 without a JSON content type, 413 over the JSON limit,
  // 400 with the byte offset if it does not parse, 400 if it is not an object.
  const json& json_body();

  const std::optional<auth::TokenInfo>& token() const { return token_; }
  std::optional<int64_t> token_id() const {
    return token_ ? std::optional<int64_t>(token_->id) : std::nullopt;
  }
  std::string actor() const { return token_ ? token_->name : "anonymous"; }
  const std::string& request_id() const { return request_id_; }

  Response reply(http::status status, const json& body) const {
    return json_response(status, body, req_.version(), req_.keep_alive());
  }

  // Set by the dispatcher.
  void set_params(std::map<std::string, std::string> p) { params_ = std::move(p); }
  void set_token(std::optional<auth::TokenInfo> t) { token_ = std::move(t); }
  void set_request_id(std::string id) { request_id_ = std::move(id); }

 private:
  const Request& req_;
  std::string path_;
  std::map<std::string, std::string> query_;
  std::map<std::string, std::string> params_;
  std::optional<auth::TokenInfo> token_;
  std::string request_id_;
  uint32_t max_json_body_bytes_;
  std::optional<json> body_;
};

using Handler = std::function<Response(RequestContext&)>;
// Takes over an upgraded connection (subscribe it to a topic, send a snapshot …).
using WebSocketHandler =
    std::function<void(RequestContext&, const std::shared_ptr<WebSocketSession>&)>;

class Router {
 public:
  void add(http::verb verb, const std::string& pattern, std::optional<auth::Role> min_role,
           Handler handler);
  void add_websocket(const std::string& pattern, std::optional<auth::Role> min_role,
                     WebSocketHandler handler);
  // A route whose body is an upload (a model, a blob): it may be as large as the server's
  // body limit. Every other route takes at most the JSON body limit.
  void add_upload(http::verb verb, const std::string& pattern, std::optional<auth::Role> min_role,
                  Handler handler);
  // A route answered on the I/O thread itself, never queued behind other work: only for a
  // handler that takes no lock another request may hold and touches no disk (the e-stop).
  // Its token is checked from memory.
  void add_inline(http::verb verb, const std::string& pattern, std::optional<auth::Role> min_role,
                  Handler handler);

  struct Route {
    http::verb verb;
    std::string pattern;
    std::vector<std::string> segments;
    std::optional<auth::Role> min_role;
    Handler handler;
    WebSocketHandler ws_handler;
    bool inline_io = false;
    bool upload = false;
  };
  struct Match {
    const Route* route;
    std::map<std::string, std::string> params;
  };

  // Throws ApiError 404 (no such path) or 405 (path exists, method does not; lists Allow).
  Match match(http::verb verb, const std::string& path) const;
  Match match_websocket(const std::string& path) const;
  // The HTTP route for this request, or null; never throws (for admission on the I/O thread).
  const Route* find(http::verb verb, const std::string& path) const;
  // The inline route for this request, or null; never throws.
  const Route* find_inline(http::verb verb, const std::string& path) const;
  const std::vector<Route>& routes() const { return routes_; }
  const std::vector<Route>& websocket_routes() const { return ws_routes_; }

 private:
  static bool matches(const Route& r, const std::vector<std::string>& segments,
                      std::map<std::string, std::string>* params);
  std::vector<Route> routes_;
  std::vector<Route> ws_routes_;
};

std::vector<std::string> split_path(const std::string& path);

}  // namespace cranio::server
