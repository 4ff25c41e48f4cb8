// The listener: HTTP/1.1 and WebSocket on one port, N I/O threads, graceful stop.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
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
  // Open connections (HTTP and WebSocket). At the cap, the connection that has waited
  // longest for a request header is closed to make room; with none waiting, the new one is
  // answered 503 and closed. Lowered to the process's file limit less a reserve.
  int max_connections = 1000;
  // Bodies being received or waiting for their handler, all connections together.
  uint64_t max_inflight_body_bytes = 1ull << 30;
};

// Deadlines of one connection. A request header must arrive whole within `header` of the
// connection becoming ready for it (idle keep-alive included); a body may pause at most
// `body_idle` between reads and must average at least `min_body_bytes_per_s` once
// `body_grace` has passed, however long it is.
struct HttpDeadlines {
  std::chrono::milliseconds header{10000};
  std::chrono::milliseconds body_idle{15000};
  std::chrono::milliseconds body_grace{10000};
  uint64_t min_body_bytes_per_s = 16u << 10;
  std::chrono::milliseconds write{300000};  // a whole response (a 256 MiB blob at 1 MB/s)
};

// Anything the server must close at shutdown.
class Connection {
 public:
  virtual ~Connection() = default;
  virtual void close_if_idle() = 0;
  // Since when this connection waits for (the rest of) a request header, in steady-clock
  // nanoseconds; 0 when it is not (a request in progress). Read from the acceptor.
  virtual int64_t waiting_for_header_since_ns() const = 0;
  // Closes it if it still waits for a header (the cap needs room).
  virtual void evict_if_waiting() = 0;
};

// The body bytes in flight, shared by all connections.
class ByteBudget {
 public:
  explicit ByteBudget(uint64_t capacity) : capacity_(capacity) {}
  bool try_take(uint64_t n);
  void give(uint64_t n) { used_.fetch_sub(n); }
  uint64_t used() const { return used_.load(); }
  uint64_t capacity() const { return capacity_; }

 private:
  const uint64_t capacity_;
  std::atomic<uint64_t> used_{0};
};

class HttpServer {
 public:
  // With `tls` every connection is HTTPS (and WebSockets wss); without it, plain HTTP.
  HttpServer(Dispatcher& dispatcher, HttpLimits limits, HttpDeadlines deadlines = {},
             std::shared_ptr<boost::asio::ssl::context> tls = nullptr);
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
  void on_accepted(boost::asio::ip::tcp::socket socket);
  // At the cap: closes the connection waiting longest for a header; false if none is.
  bool evict_one();
  void refuse_at_cap(boost::asio::ip::tcp::socket& socket);
  void back_off_accept(const boost::system::error_code& ec);

  std::shared_ptr<boost::asio::ssl::context> tls_;
  Dispatcher& dispatcher_;
  HttpLimits limits_;
  HttpDeadlines deadlines_;
  std::shared_ptr<ByteBudget> budget_;
  std::unique_ptr<boost::asio::steady_timer> accept_timer_;
  std::chrono::milliseconds accept_backoff_{0};
  uint64_t accept_failures_ = 0;
  uint64_t refused_at_cap_ = 0;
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
