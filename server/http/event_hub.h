// Fan-out of JSON messages to WebSocket subscribers, by topic ("events", later
// "session/<id>"). publish() never blocks on a client: each subscriber has its own bounded
// queue (see WebSocketSession).
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "http/websocket_session.h"

namespace cranio::server {

class EventHub {
 public:
  void subscribe(const std::string& topic, const std::shared_ptr<WebSocketSession>& session);
  void publish(const std::string& topic, const json& message);
  size_t subscriber_count(const std::string& topic);
  // Sends a close frame to every subscriber (shutdown).
  void close_all();

 private:
  std::mutex mutex_;
  std::map<std::string, std::vector<std::weak_ptr<WebSocketSession>>> topics_;
};

}  // namespace cranio::server
