#include "http/types.h"

namespace cranio::server {

json error_body(const std::string& code, const std::string& message, const json& details) {
  return {{"error", {{"code", code}, {"message", message}, {"details", details}}}};
}

Response json_response(http::status status, const json& body, unsigned http_version,
                       bool keep_alive) {
  Response res{status, http_version};
  res.set(http::field::content_type, "application/json");
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(keep_alive);
  res.body() = body.dump(-1, ' ', false, json::error_handler_t::replace);
  res.prepare_payload();
  return res;
}

Response bytes_response(const Request& req, const std::string& media_type,
                        const std::string& content_hash, std::string body) {
  Response res{http::status::ok, req.version()};
  res.set(http::field::content_type, media_type);
  res.set(http::field::etag, "\"" + content_hash + "\"");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

Response error_response(http::status status, const std::string& code, const std::string& message,
                        const json& details, unsigned http_version, bool keep_alive) {
  return json_response(status, error_body(code, message, details), http_version, keep_alive);
}

}  // namespace cranio::server
