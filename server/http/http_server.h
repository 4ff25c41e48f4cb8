// The listener: HTTP/1.1 and WebSocket on one port, N I/O threads, graceful stop.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "http/dispatcher.h"

namespace cranio::server {

struct HttpLimits {
  uint64_t max_body_bytes;
  uint32_t max_header_bytes;
};

// Anything the server must close at shutdown.
class Connection {
 public:
  virtual ~Connection() = default;
  virtual void close_if_idle() = 0;
};

class HttpServer {
 public:
  HttpServer(Dispatcher& dispatcher, HttpLimits limits);
  ~HttpServer();

  // Binds and listens; throws std::runtime_error with the address on failure.
  void listen(const std::string& address, uint16_t port);
  uint16_t bound_port() const { return bound_port_; }
  // Runs the I/O threads until stop(); the calling thread is one of them.
  void run(int threads);
  // Thread-safe: stops accepting, lets requests in flight finish (bounded by a grace
  // period), then returns from run().
  void stop();
  boost::asio::io_context& io_context() { return ioc_; }

 private:
  void do_accept();

  Dispatcher& dispatcher_;
  HttpLimits limits_;
  boost::asio::io_context ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  uint16_t bound_port_ = 0;
  std::vector<std::thread> threads_;
  // Live connections (HTTP sessions and WebSockets), counted for a graceful stop.
  std::shared_ptr<std::atomic<int>> live_ = std::make_shared<std::atomic<int>>(0);
  std::mutex connections_mutex_;
  std::vector<std::weak_ptr<Connection>> connections_;
};

}  // namespace cranio::server
