// One WebSocket client. Outbound messages go through a bounded queue: when a client is too
// slow, the oldest droppable queued messages are dropped and counted, so a slow client loses
// frames (never events) and never holds up the publisher (nor the control thread behind it).
#pragma once

#include <atomic>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <functional>
#include <memory>
#include <string>

#include "http/types.h"

namespace cranio::server {

namespace websocket = beast::websocket;

// What routes, the event hub and live sessions hold: the same over plain TCP and over TLS
// (websocket_session.cc implements it for both streams).
class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  using TextHandler = std::function<void(const std::string&)>;
  using CloseHandler = std::function<void()>;

  virtual ~WebSocketSession() = default;

  // Completes the upgrade and sends what was queued. Reading starts with start_reading(), once
  // the route has set its handlers (a message read before would find no handler).
  virtual void accept(Request req) = 0;
  // Thread-safe: starts the read loop once the upgrade is complete.
  virtual void start_reading() = 0;
  // Thread-safe; never blocks. A full queue drops its oldest droppable message (live frames);
  // messages that must arrive (events, state, the end) are never dropped.
  virtual void send(std::shared_ptr<const std::string> text, bool droppable = true) = 0;
  // Thread-safe: sends a close frame after what is queued.
  virtual void close(websocket::close_code code = websocket::close_code::going_away) = 0;

  // Thread-safe (routes set them from a worker; they run on the connection's strand). A close
  // handler set after the connection closed runs at once.
  virtual void on_text(TextHandler handler) = 0;
  virtual void on_close(CloseHandler handler) = 0;
  // Keeps `token` alive while the connection is open (the server counts live connections).
  void hold(std::shared_ptr<void> token) { token_ = std::move(token); }
  uint64_t dropped_messages() const { return dropped_.load(); }
  bool open() const { return open_.load(); }

 protected:
  std::atomic<bool> open_{true};
  std::atomic<uint64_t> dropped_{0};
  std::shared_ptr<void> token_;
};

// A WebSocket over the connection's stream, upgraded from HTTP.
std::shared_ptr<WebSocketSession> make_websocket_session(beast::tcp_stream&& stream,
                                                         size_t max_queue_messages);
std::shared_ptr<WebSocketSession> make_websocket_session(
    beast::ssl_stream<beast::tcp_stream>&& stream, size_t max_queue_messages);

}  // namespace cranio::server
