#include "http/router.h"

#include <charconv>

#include "util/bounded_json.h"

namespace cranio::server {

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < path.size()) {
    while (i < path.size() && path[i] == '/') ++i;
    const size_t j = path.find('/', i);
    const size_t end = j == std::string::npos ? path.size() : j;
    if (end > i) out.push_back(path.substr(i, end - i));
    i = end;
  }
  return out;
}

std::optional<std::string> RequestContext::query_param(const std::string& key) const {
  auto it = query_.find(key);
  if (it == query_.end()) return std::nullopt;
  return it->second;
}

const std::string& RequestContext::param(const std::string& name) const {
  auto it = params_.find(name);
  if (it == params_.end())
    throw ApiError(http::status::internal_server_error, "internal", "route has no {" + name + "}");
  return it->second;
}

int64_t RequestContext::param_id(const std::string& name) const {
  const std::string& text = param(name);
  int64_t v = 0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size() || v <= 0)
    throw ApiError(http::status::bad_request, "bad_parameter",
                   "path parameter '" + name + "' must be a positive integer, got '" + text + "'",
                   {{"parameter", name}, {"value", text}});
  return v;
}

const json& RequestContext::json_body() {
  if (body_) return *body_;
  const auto type = std::string(req_[http::field::content_type]);
  const auto semicolon = type.find(';');
  std::string media = type.substr(0, semicolon);
  while (!media.empty() && media.back() == ' ') media.pop_back();
  for (auto& ch : media) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (media != "application/json")
    throw ApiError(http::status::unsupported_media_type, "unsupported_media_type",
                   "this route takes a JSON body: send Content-Type: application/json",
                   {{"content_type", type}});
  if (req_.body().size() > max_json_body_bytes_)
    throw ApiError(http::status::payload_too_large, "payload_too_large",
                   "JSON body of " + std::to_string(req_.body().size()) +
                       " bytes exceeds the limit of " + std::to_string(max_json_body_bytes_),
                   {{"limit_bytes", max_json_body_bytes_}});
  try {
    body_ = parse_bounded_json(req_.body());
  } catch (const JsonInputError& e) {
    json details = {{"reason", e.what()}};
    if (e.kind() == JsonInputError::Kind::kSyntax)
      details["byte"] = e.byte();
    else
      details["pointer"] = e.pointer();
    if (e.kind() == JsonInputError::Kind::kTooDeep) details["max_depth"] = JsonLimits{}.max_depth;
    throw ApiError(http::status::bad_request, "invalid_json",
                   e.kind() == JsonInputError::Kind::kSyntax
                       ? std::string("request body is not valid JSON")
                       : std::string("request body refused: ") + e.what(),
                   details);
  }
  if (!body_->is_object()) {
    body_.reset();
    throw ApiError(http::status::bad_request, "invalid_json", "request body must be a JSON object");
  }
  return *body_;
}

void Router::add(http::verb verb, const std::string& pattern, std::optional<auth::Role> min_role,
                 Handler handler) {
  routes_.push_back({verb, pattern, split_path(pattern), min_role, std::move(handler), {}});
}

void Router::add_inline(http::verb verb, const std::string& pattern,
                        std::optional<auth::Role> min_role, Handler handler) {
  routes_.push_back({verb, pattern, split_path(pattern), min_role, std::move(handler), {}, true});
}

void Router::add_upload(http::verb verb, const std::string& pattern,
                        std::optional<auth::Role> min_role, Handler handler) {
  routes_.push_back(
      {verb, pattern, split_path(pattern), min_role, std::move(handler), {}, false, true});
}

const Router::Route* Router::find(http::verb verb, const std::string& path) const {
  const auto segments = split_path(path);
  std::map<std::string, std::string> params;
  for (const auto& r : routes_)
    if ((r.verb == verb || (verb == http::verb::head && r.verb == http::verb::get)) &&
        matches(r, segments, &params))
      return &r;
  return nullptr;
}

const Router::Route* Router::find_inline(http::verb verb, const std::string& path) const {
  const auto segments = split_path(path);
  std::map<std::string, std::string> params;
  for (const auto& r : routes_)
    if (r.inline_io && r.verb == verb && matches(r, segments, &params)) return &r;
  return nullptr;
}

void Router::add_websocket(const std::string& pattern, std::optional<auth::Role> min_role,
                           WebSocketHandler handler) {
  ws_routes_.push_back(
      {http::verb::get, pattern, split_path(pattern), min_role, {}, std::move(handler)});
}

bool Router::matches(const Route& r, const std::vector<std::string>& segments,
                     std::map<std::string, std::string>* params) {
  if (r.segments.size() != segments.size()) return false;
  std::map<std::string, std::string> found;
  for (size_t i = 0; i < segments.size(); ++i) {
    const std::string& want = r.segments[i];
    if (want.size() > 2 && want.front() == '{' && want.back() == '}')
      found[want.substr(1, want.size() - 2)] = segments[i];
    else if (want != segments[i])
      return false;
  }
  *params = std::move(found);
  return true;
}

Router::Match Router::match(http::verb verb, const std::string& path) const {
  const auto segments = split_path(path);
  std::string allow;
  for (const Route& r : routes_) {
    std::map<std::string, std::string> params;
    if (!matches(r, segments, &params)) continue;
    if (r.verb == verb || (verb == http::verb::head && r.verb == http::verb::get))
      return {&r, std::move(params)};
    if (!allow.empty()) allow += ", ";
    allow += std::string(http::to_string(r.verb));
  }
  if (!allow.empty())
    throw ApiError(http::status::method_not_allowed, "method_not_allowed",
                   std::string(http::to_string(verb)) + " is not allowed on " + path,
                   {{"allow", allow}});
  throw ApiError(http::status::not_found, "not_found", "no route " + path, {{"path", path}});
}

Router::Match Router::match_websocket(const std::string& path) const {
  const auto segments = split_path(path);
  for (const Route& r : ws_routes_) {
    std::map<std::string, std::string> params;
    if (matches(r, segments, &params)) return {&r, std::move(params)};
  }
  throw ApiError(http::status::not_found, "not_found", "no WebSocket route " + path,
                 {{"path", path}});
}

}  // namespace cranio::server
