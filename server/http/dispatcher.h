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

// What the HTTP layer may read of a request, decided on its header alone.
struct Admission {
  std::optional<Response> refusal;  // set: write this and close; no body byte is read
  uint64_t max_body_bytes = 0;      // the route's limit
};

struct UpgradeDecision {
  std::optional<Response> refusal;  // set: write this and do not upgrade
  std::function<void(const std::shared_ptr<WebSocketSession>&)> attach;
};

class Dispatcher {
 public:
  using Done = std::function<void(Response)>;
  using UpgradeDone = std::function<void(UpgradeDecision)>;
  virtual ~Dispatcher() = default;
  // Answers `req`: `done` is called exactly once, on any thread, with the response (errors as
  // envelope responses). The e-stop is answered before handle() returns; everything else runs
  // on a worker and may be refused with 503 when the workers are saturated. Never throws.
  virtual void handle(std::shared_ptr<const Request> req, const std::string& remote, Done done) = 0;
  // Before any body byte is read, on the I/O thread, from memory only (no database, no disk,
  // no lock another request may hold): the route exists, its token is valid with the role
  // the route needs, and the declared length fits the route's limit. Never throws.
  virtual Admission admit(const Request& header, const std::string& remote) = 0;
  // Decides on a WebSocket upgrade (authentication, the route), like handle().
  virtual void upgrade(std::shared_ptr<const Request> req, const std::string& remote,
                       UpgradeDone done) = 0;
  // Runs a WebSocket route's attach step off the I/O threads (it reads the database).
  virtual void attach(std::function<void()> job) = 0;
  // An error detected by the HTTP layer itself (limits, malformed requests). Called on an I/O
  // thread: it must not block (the log is written elsewhere).
  virtual void log_transport_error(const std::string& remote, const std::string& what,
                                   int status) = 0;
};

}  // namespace cranio::server
