// What the HTTP layer asks of the application: answer a request, or take over an upgraded
// WebSocket connection.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "http/types.h"

namespace cranio::server {

class WebSocketSession;

struct UpgradeDecision {
  std::optional<Response> refusal;  // set: write this and do not upgrade
  std::function<void(const std::shared_ptr<WebSocketSession>&)> attach;
};

class Dispatcher {
 public:
  virtual ~Dispatcher() = default;
  // Never throws: errors come back as envelope responses.
  virtual Response handle(const Request& req, const std::string& remote) = 0;
  virtual UpgradeDecision upgrade(const Request& req, const std::string& remote) = 0;
  // An error detected by the HTTP layer itself (limits, malformed requests).
  virtual void log_transport_error(const std::string& remote, const std::string& what,
                                   int status) = 0;
};

}  // namespace cranio::server
