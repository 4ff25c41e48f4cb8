// A small blocking HTTP/WebSocket client over real loopback sockets, for tests.
#pragma once

#include <gtest/gtest.h>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

namespace cranio::testing {

namespace http = boost::beast::http;
using nlohmann::json;

struct HttpResult {
  int status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  json body_json() const { return json::parse(body, nullptr, false); }
  std::string header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? "" : it->second;
  }
};

HttpResult request(uint16_t port, http::verb verb, const std::string& target,
                   const std::string& token = "", const std::string& body = "",
                   const std::string& content_type = "application/json",
                   std::map<std::string, std::string> extra_headers = {});

// Sends raw bytes and returns everything the server sends back before it closes (or 5 s).
std::string raw_exchange(uint16_t port, const std::string& bytes);

// True if `r` carries the one error envelope with the given HTTP status and code.
::testing::AssertionResult is_error(const HttpResult& r, int status, const std::string& code);

class WsClient {
 public:
  // Connects and upgrades; throws boost::system::system_error if refused.
  WsClient(uint16_t port, const std::string& target, const std::string& bearer = "");
  ~WsClient();
  // The next text message as JSON; throws on timeout (seconds).
  json read(double timeout_s = 5.0);
  void write(const std::string& text);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The status and body of a refused upgrade.
HttpResult ws_refusal(uint16_t port, const std::string& target);

}  // namespace cranio::testing
