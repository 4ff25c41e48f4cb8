// HTTP vocabulary shared by the server's parts: request/response types and the API error.
#pragma once

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace cranio::server {

namespace beast = boost::beast;
namespace http = beast::http;
using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;
using nlohmann::json;

// Thrown by handlers; becomes {"error":{"code","message","details"}} with `status`.
class ApiError : public std::runtime_error {
 public:
  ApiError(http::status status, std::string code, const std::string& message,
           json details = json::object())
      : std::runtime_error(message),
        status_(status),
        code_(std::move(code)),
        details_(std::move(details)) {}
  http::status status() const { return status_; }
  const std::string& code() const { return code_; }
  const json& details() const { return details_; }

 private:
  http::status status_;
  std::string code_;
  json details_;
};

// The one error envelope, for every 4xx/5xx.
json error_body(const std::string& code, const std::string& message, const json& details);
Response error_response(http::status status, const std::string& code, const std::string& message,
                        const json& details, unsigned http_version, bool keep_alive);
Response json_response(http::status status, const json& body, unsigned http_version,
                       bool keep_alive);
// A 200 with raw bytes (a blob, a mesh); the ETag is the content hash.
Response bytes_response(const Request& req, const std::string& media_type,
                        const std::string& content_hash, std::string body);

}  // namespace cranio::server
