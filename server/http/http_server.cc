#include "http/http_server.h"

#include <sys/resource.h>
#include <algorithm>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/core/detect_ssl.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <limits>
#include <optional>

#include "http/websocket_session.h"
#include "log.h"

namespace cranio::server {
namespace {

namespace net = boost::asio;
using tcp = net::ip::tcp;

constexpr size_t kWebSocketQueueMessages = 512;
// Connections kept free under the file limit: plugins, the database, logs, imports.
constexpr int kReservedFileDescriptors = 64;

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Body bytes taken from the budget, given back when the request is answered.
class Reservation {
 public:
  Reservation(std::shared_ptr<ByteBudget> budget, uint64_t n) : budget_(std::move(budget)), n_(n) {}
  ~Reservation() { budget_->give(n_); }
  Reservation(const Reservation&) = delete;
  Reservation& operator=(const Reservation&) = delete;

 private:
  std::shared_ptr<ByteBudget> budget_;
  uint64_t n_;
};

// Counts a live connection for as long as it exists.
struct LiveToken {
  explicit LiveToken(std::shared_ptr<std::atomic<int>> c) : count(std::move(c)) {
    count->fetch_add(1);
  }
  ~LiveToken() { count->fetch_sub(1); }
  std::shared_ptr<std::atomic<int>> count;
};

// One connection: reads requests one after another (keep-alive), enforcing header and body
// limits before the body is read, and hands WebSocket upgrades off.
// Stream: beast::tcp_stream (plain HTTP) or beast::ssl_stream over it (HTTPS).
template <typename Stream>
class HttpSession : public Connection, public std::enable_shared_from_this<HttpSession<Stream>> {
  static constexpr bool kTls = !std::is_same_v<Stream, beast::tcp_stream>;

 public:
  HttpSession(Stream&& stream, Dispatcher& dispatcher, HttpLimits limits, HttpDeadlines deadlines,
              std::shared_ptr<ByteBudget> budget, std::shared_ptr<std::atomic<int>> live)
      : stream_(std::move(stream)),
        dispatcher_(dispatcher),
        limits_(limits),
        deadlines_(deadlines),
        budget_(std::move(budget)),
        live_(std::move(live)) {
    live_->fetch_add(1);
    beast::error_code ec;
    const auto ep = lowest().socket().remote_endpoint(ec);
    remote_ = ec ? "?" : ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  ~HttpSession() override { live_->fetch_sub(1); }

  void run() {
    net::dispatch(stream_.get_executor(), [self = this->shared_from_this()] {
      if constexpr (kTls)
        self->detect_tls();
      else
        self->read_header();
    });
  }

  // Shutdown: a connection waiting for its next request is closed; one in the middle of a
  // request finishes it first (it will not be kept alive: stopping_ is set).
  void close_if_idle() override {
    net::post(stream_.get_executor(), [self = this->shared_from_this()] {
      self->stopping_ = true;
      if (self->idle_) self->close();
    });
  }

  int64_t waiting_for_header_since_ns() const override { return header_since_ns_.load(); }

  void evict_if_waiting() override {
    net::post(stream_.get_executor(), [self = this->shared_from_this()] {
      if (self->header_since_ns_.load() != 0) self->close();
    });
  }

 private:
  beast::tcp_stream& lowest() { return beast::get_lowest_layer(stream_); }

  // HTTPS: a client speaking plain HTTP to this port is told so (in plain HTTP) instead of
  // failing a handshake it does not understand; the handshake has the header deadline.
  void detect_tls() {
    header_since_ns_ = now_ns();
    lowest().expires_after(deadlines_.header);
    beast::async_detect_ssl(stream_.next_layer(), buffer_,
                            [self = this->shared_from_this()](beast::error_code ec, bool is_tls) {
                              if (ec) return self->close();
                              if (!is_tls) return self->refuse_plain_http();
                              self->stream_.async_handshake(
                                  net::ssl::stream_base::server, self->buffer_.data(),
                                  [self](beast::error_code e, size_t used) {
                                    if (e) {
                                      self->dispatcher_.log_transport_error(
                                          self->remote_, "TLS handshake failed: " + e.message(),
                                          400);
                                      return self->close();
                                    }
                                    self->buffer_.consume(used);
                                    self->read_header();
                                  });
                            });
  }

  void refuse_plain_http() {
    if constexpr (kTls) {
      dispatcher_.log_transport_error(remote_, "plain HTTP on the HTTPS port", 400);
      static const std::string kReply = [] {
        const std::string body =
            error_body("https_required", "this port speaks HTTPS only: use https://",
                       json::object())
                .dump();
        return "HTTP/1.1 400 Bad Request\r\nContent-Type: application/json\r\nConnection: "
               "close\r\nContent-Length: " +
               std::to_string(body.size()) + "\r\n\r\n" + body;
      }();
      // Then read (raw) what the client still sends, so the reply is not lost to a reset.
      net::async_write(stream_.next_layer(), net::buffer(kReply),
                       [self = this->shared_from_this()](beast::error_code ec, size_t) {
                         if (ec) return self->close();
                         self->raw_drain_ = true;
                         self->drain_and_close();
                       });
    }
  }

  void read_header() {
    if (stopping_) return close();
    idle_ = buffer_.size() == 0;
    parser_.emplace();
    parser_->header_limit(limits_.max_header_bytes);
    // The route's limit is set once the header is admitted: checking the declared length
    // against the largest one here would answer 413 before 401 to an anonymous client.
    parser_->body_limit(std::numeric_limits<std::uint64_t>::max());
    reservation_.reset();
    header_since_ns_ = now_ns();
    lowest().expires_after(deadlines_.header);
    http::async_read_header(
        stream_, buffer_, *parser_,
        [self = this->shared_from_this()](beast::error_code ec, size_t) { self->on_header(ec); });
  }

  void on_header(beast::error_code ec) {
    idle_ = false;
    header_since_ns_ = 0;
    if (ec) return on_read_error(ec);
    auto& req = parser_->get();
    if (!websocket::is_upgrade(req)) {
      // Route, token and length are judged on the header: a refused body is never read.
      Admission admission = dispatcher_.admit(req, remote_);
      if (admission.refusal) return write_then_close(std::move(*admission.refusal));
      const auto length = parser_->content_length();
      if (length && *length > admission.max_body_bytes)
        return refuse_too_large(admission.max_body_bytes);
      parser_->body_limit(admission.max_body_bytes);
      // A chunked body of unknown length holds the route's whole limit until it is answered.
      const uint64_t want = length ? *length : (parser_->is_done() ? 0 : admission.max_body_bytes);
      if (want > 0) {
        if (!budget_->try_take(want)) return refuse_busy_budget(want);
        reservation_ = std::make_unique<Reservation>(budget_, want);
      }
    }
    if (websocket::is_upgrade(req)) {
      // An upgrade request has no body worth reading; finish the message and hand it off.
      return http::async_read(stream_, buffer_, *parser_,
                              [self = this->shared_from_this()](beast::error_code e, size_t) {
                                if (e) return self->on_read_error(e);
                                self->on_upgrade();
                              });
    }
    if (beast::iequals(req[http::field::expect], "100-continue")) {
      // Tell the client to send the body only after the header passed the limits.
      auto cont = std::make_shared<http::response<http::empty_body>>(http::status::continue_,
                                                                     req.version());
      return http::async_write(
          stream_, *cont, [self = this->shared_from_this(), cont](beast::error_code e, size_t) {
            if (e) return self->close();
            self->read_body();
          });
    }
    read_body();
  }

  void read_body() {
    body_started_ = std::chrono::steady_clock::now();
    body_bytes_ = 0;
    read_body_some();
  }

  // The body in pieces, so that each pause and the average rate can be judged.
  void read_body_some() {
    if (parser_->is_done()) return on_request();
    lowest().expires_after(deadlines_.body_idle);
    http::async_read_some(stream_, buffer_, *parser_,
                          [self = this->shared_from_this()](beast::error_code ec, size_t n) {
                            if (ec) return self->on_read_error(ec);
                            self->body_bytes_ += n;
                            if (self->too_slow()) return self->refuse_too_slow();
                            self->read_body_some();
                          });
  }

  bool too_slow() const {
    const auto elapsed = std::chrono::steady_clock::now() - body_started_;
    if (elapsed < deadlines_.body_grace) return false;
    const double s = std::chrono::duration<double>(elapsed).count();
    return static_cast<double>(body_bytes_) / s <
           static_cast<double>(deadlines_.min_body_bytes_per_s);
  }

  void refuse(http::status status, const std::string& code, const std::string& message,
              json details) {
    dispatcher_.log_transport_error(remote_, message, static_cast<int>(status));
    Response res = error_response(status, code, message, details, 11, false);
    if (status == http::status::service_unavailable) res.set(http::field::retry_after, "1");
    write_then_close(std::move(res));
  }

  void refuse_too_large(uint64_t limit) {
    refuse(http::status::payload_too_large, "payload_too_large",
           "request body exceeds " + std::to_string(limit) + " bytes for this route",
           {{"limit_bytes", limit}});
  }

  void refuse_busy_budget(uint64_t want) {
    refuse(http::status::service_unavailable, "busy",
           "the server is receiving " + std::to_string(budget_->used()) + " body bytes already; " +
               std::to_string(want) + " more would pass its budget of " +
               std::to_string(budget_->capacity()) + "; retry shortly",
           {{"inflight_bytes", budget_->used()}, {"budget_bytes", budget_->capacity()}});
  }

  void refuse_too_slow() {
    refuse(http::status::request_timeout, "body_too_slow",
           "the body arrived at " +
               std::to_string(static_cast<uint64_t>(
                   static_cast<double>(body_bytes_) /
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - body_started_)
                       .count())) +
               " bytes/s, below the minimum of " + std::to_string(deadlines_.min_body_bytes_per_s),
           {{"min_bytes_per_s", deadlines_.min_body_bytes_per_s}});
  }

  void on_read_error(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == net::error::eof ||
        ec == net::error::connection_reset || ec == net::error::operation_aborted)
      return close();
    if (ec == beast::error::timeout) {
      // The stream has closed the socket: nothing can be answered. A stalled body is logged
      // (a client in trouble); a header that never came (idle keep-alive, slowloris) is not.
      if (parser_ && parser_->is_header_done())
        dispatcher_.log_transport_error(
            remote_, "body stalled for " + std::to_string(deadlines_.body_idle.count()) + " ms",
            408);
      return close();
    }
    http::status status = http::status::bad_request;
    std::string code = "bad_request";
    std::string message = "malformed HTTP request: " + ec.message();
    if (ec == http::error::header_limit) {
      status = http::status::request_header_fields_too_large;
      code = "header_too_large";
      message =
          "request header block exceeds " + std::to_string(limits_.max_header_bytes) + " bytes";
    } else if (ec == http::error::body_limit) {
      status = http::status::payload_too_large;
      code = "payload_too_large";
      message = "request body exceeds " + std::to_string(limits_.max_body_bytes) + " bytes";
    }
    dispatcher_.log_transport_error(remote_, message, static_cast<int>(status));
    json details = json::object();
    if (status == http::status::payload_too_large) details["limit_bytes"] = limits_.max_body_bytes;
    if (status == http::status::request_header_fields_too_large)
      details["limit_bytes"] = limits_.max_header_bytes;
    write_then_close(error_response(status, code, message, details, 11, false));
  }

  // The handler runs elsewhere (a worker, or inline for the e-stop); its response comes back
  // to this connection's strand. No further request is read meanwhile.
  void on_request() {
    auto req = std::make_shared<const Request>(parser_->release());
    dispatcher_.handle(req, remote_, [self = this->shared_from_this(), req](Response res) {
      net::post(self->stream_.get_executor(), [self, req, res = std::move(res)]() mutable {
        self->respond(*req, std::move(res));
      });
    });
  }

  void respond(const Request& req, Response res) {
    reservation_.reset();
    const bool keep = res.keep_alive() && req.keep_alive() && !stopping_;
    res.keep_alive(keep);
    write(std::move(res), !keep);
  }

  void on_upgrade() {
    auto req = std::make_shared<const Request>(parser_->release());
    dispatcher_.upgrade(req, remote_, [self = this->shared_from_this(), req](UpgradeDecision d) {
      net::post(self->stream_.get_executor(), [self, req, d = std::move(d)]() mutable {
        self->finish_upgrade(*req, std::move(d));
      });
    });
  }

  void finish_upgrade(const Request& req, UpgradeDecision decision) {
    if (decision.refusal) return write_then_close(std::move(*decision.refusal));
    auto ws = make_websocket_session(std::move(stream_), kWebSocketQueueMessages);
    ws->hold(std::make_shared<LiveToken>(live_));
    ws->accept(Request(req));
    // What the route sends first (a snapshot from the database) is queued from a worker.
    if (decision.attach)
      dispatcher_.attach([attach = std::move(decision.attach), ws] {
        try {
          attach(ws);
        } catch (const std::exception& e) {
          log::warn("ws.attach_failed", {{"reason", e.what()}});
          ws->close(websocket::close_code::internal_error);
        }
        ws->start_reading();  // after the route's handlers, which are posted before this
      });
    else
      ws->start_reading();
  }

  void write(Response res, bool close_after) {
    auto shared = std::make_shared<Response>(std::move(res));
    lowest().expires_after(deadlines_.write);
    http::async_write(
        stream_, *shared,
        [self = this->shared_from_this(), shared, close_after](beast::error_code ec, size_t) {
          if (ec || close_after) return self->drain_and_close();
          self->read_header();
        });
  }

  void write_then_close(Response res) {
    res.keep_alive(false);
    write(std::move(res), true);
  }

  // After refusing a request whose body we did not read, read (and discard) for a moment so
  // the client sees our response instead of a reset.
  void drain_and_close() {
    beast::error_code ec;
    lowest().socket().shutdown(tcp::socket::shutdown_send, ec);
    lowest().expires_after(std::chrono::seconds(2));
    header_since_ns_ = now_ns();  // answered: the first to go when the cap needs room
    drain_buffer_ = std::make_shared<std::array<char, 16384>>();
    drain();
  }

  void drain() {
    auto next = [self = this->shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return self->close();
      self->drained_ += self->drain_buffer_->size();
      if (self->drained_ > (64u << 20)) return self->close();
      self->drain();
    };
    if (raw_drain_)
      lowest().async_read_some(net::buffer(*drain_buffer_), std::move(next));
    else
      stream_.async_read_some(net::buffer(*drain_buffer_), std::move(next));
  }

  void close() {
    header_since_ns_ = 0;
    reservation_.reset();
    beast::error_code ec;
    lowest().socket().shutdown(tcp::socket::shutdown_both, ec);
    lowest().socket().close(ec);
  }

  Stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Dispatcher& dispatcher_;
  HttpLimits limits_;
  HttpDeadlines deadlines_;
  std::shared_ptr<ByteBudget> budget_;
  std::unique_ptr<Reservation> reservation_;
  std::chrono::steady_clock::time_point body_started_;
  uint64_t body_bytes_ = 0;
  std::atomic<int64_t> header_since_ns_{0};
  std::string remote_;
  std::shared_ptr<std::array<char, 16384>> drain_buffer_;
  size_t drained_ = 0;
  std::shared_ptr<std::atomic<int>> live_;
  bool raw_drain_ = false;  // drain below TLS (a plain-HTTP client told to use HTTPS)
  bool idle_ = false;       // waiting for the first byte of a request
  bool stopping_ = false;   // server is shutting down
};

}  // namespace

bool ByteBudget::try_take(uint64_t n) {
  uint64_t used = used_.load();
  do {
    if (n > capacity_ || used > capacity_ - n) return false;
  } while (!used_.compare_exchange_weak(used, used + n));
  return true;
}

HttpServer::HttpServer(Dispatcher& dispatcher, HttpLimits limits, HttpDeadlines deadlines,
                       std::shared_ptr<boost::asio::ssl::context> tls)
    : tls_(std::move(tls)),
      dispatcher_(dispatcher),
      limits_(limits),
      deadlines_(deadlines),
      budget_(std::make_shared<ByteBudget>(limits.max_inflight_body_bytes)),
      acceptor_(net::make_strand(ioc_)) {
  rlimit files{};
  if (getrlimit(RLIMIT_NOFILE, &files) == 0 && files.rlim_cur != RLIM_INFINITY) {
    const auto room = static_cast<int64_t>(files.rlim_cur) - kReservedFileDescriptors;
    if (room < limits_.max_connections) {
      log::warn("http.connection_cap_lowered",
                {{"max_connections", limits_.max_connections},
                 {"to", std::max<int64_t>(room, 8)},
                 {"file_limit", static_cast<int64_t>(files.rlim_cur)}});
      limits_.max_connections = static_cast<int>(std::max<int64_t>(room, 8));
    }
  }
  accept_timer_ = std::make_unique<net::steady_timer>(acceptor_.get_executor());
}

HttpServer::~HttpServer() {
  ioc_.stop();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
}

void HttpServer::listen(const std::string& address, uint16_t port) {
  beast::error_code ec;
  const auto addr = net::ip::make_address(address, ec);
  if (ec) throw std::runtime_error("bad bind address '" + address + "': " + ec.message());
  const tcp::endpoint endpoint{addr, port};
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    throw std::runtime_error("cannot listen on " + address + ":" + std::to_string(port) + ": " +
                             ec.message());
  bound_port_ = acceptor_.local_endpoint().port();
  do_accept();
}

void HttpServer::do_accept() {
  acceptor_.async_accept(net::make_strand(ioc_), [this](beast::error_code ec, tcp::socket s) {
    if (ec == net::error::operation_aborted) return;  // stopping
    if (ec) return back_off_accept(ec);
    accept_backoff_ = std::chrono::milliseconds(0);
    on_accepted(std::move(s));
    if (acceptor_.is_open()) do_accept();
  });
}

// Out of file descriptors (EMFILE/ENFILE) or buffers: accepting again at once would spin
// at 100 % CPU and log a line per try. Wait, doubling up to 1 s, and log one line per streak.
void HttpServer::back_off_accept(const boost::system::error_code& ec) {
  ++accept_failures_;
  if (accept_backoff_.count() == 0)
    dispatcher_.log_transport_error("acceptor", "accept failed: " + ec.message(), 503);
  accept_backoff_ = std::clamp(accept_backoff_ * 2, std::chrono::milliseconds(10),
                               std::chrono::milliseconds(1000));
  accept_timer_->expires_after(accept_backoff_);
  accept_timer_->async_wait([this](beast::error_code e) {
    if (!e && acceptor_.is_open()) do_accept();
  });
}

void HttpServer::on_accepted(tcp::socket s) {
  std::lock_guard lock(connections_mutex_);
  std::erase_if(connections_, [](const auto& w) { return w.expired(); });
  if (live_->load() >= limits_.max_connections && !evict_one()) return refuse_at_cap(s);
  if (tls_) {
    using TlsStream = beast::ssl_stream<beast::tcp_stream>;
    auto session =
        std::make_shared<HttpSession<TlsStream>>(TlsStream(beast::tcp_stream(std::move(s)), *tls_),
                                                 dispatcher_, limits_, deadlines_, budget_, live_);
    connections_.push_back(session);
    return session->run();
  }
  auto session = std::make_shared<HttpSession<beast::tcp_stream>>(
      beast::tcp_stream(std::move(s)), dispatcher_, limits_, deadlines_, budget_, live_);
  connections_.push_back(session);
  session->run();
}

bool HttpServer::evict_one() {
  std::shared_ptr<Connection> oldest;
  int64_t oldest_ns = 0;
  for (const auto& w : connections_) {
    auto c = w.lock();
    if (!c) continue;
    const int64_t since = c->waiting_for_header_since_ns();
    if (since != 0 && (!oldest || since < oldest_ns)) {
      oldest = c;
      oldest_ns = since;
    }
  }
  if (!oldest) return false;
  oldest->evict_if_waiting();
  return true;
}

// Every connection is busy with a request: this one gets a 503 in one non-blocking write.
void HttpServer::refuse_at_cap(tcp::socket& s) {
  if (refused_at_cap_++ % 1000 == 0)
    dispatcher_.log_transport_error("acceptor",
                                    "connection cap of " + std::to_string(limits_.max_connections) +
                                        " reached (" + std::to_string(refused_at_cap_) +
                                        " refused so far)",
                                    503);
  static const std::string kReply = [] {
    const std::string body =
        error_body("busy", "too many open connections; retry shortly", json::object()).dump();
    return "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nRetry-After: "
           "1\r\nConnection: close\r\nContent-Length: " +
           std::to_string(body.size()) + "\r\n\r\n" + body;
  }();
  beast::error_code ec;
  s.non_blocking(true, ec);
  s.write_some(net::buffer(kReply), ec);
  s.shutdown(tcp::socket::shutdown_both, ec);
  s.close(ec);
}

void HttpServer::run(int threads) {
  for (int i = 1; i < threads; ++i) threads_.emplace_back([this] { ioc_.run(); });
  ioc_.run();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
}

void HttpServer::stop() {
  net::post(acceptor_.get_executor(), [this] {
    beast::error_code ec;
    acceptor_.close(ec);
    {
      std::lock_guard lock(connections_mutex_);
      for (auto& w : connections_)
        if (auto c = w.lock()) c->close_if_idle();
      connections_.clear();
    }
    // Requests in flight get a grace period; then whatever is left (a stuck client, a
    // WebSocket that ignores its close frame) is cut.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    auto timer = std::make_shared<net::steady_timer>(ioc_);
    auto poll = std::make_shared<std::function<void()>>();
    *poll = [this, timer, deadline, poll] {
      if (live_->load() == 0 || std::chrono::steady_clock::now() >= deadline) {
        ioc_.stop();
        *poll = nullptr;  // break the self-reference
        return;
      }
      timer->expires_after(std::chrono::milliseconds(20));
      timer->async_wait([poll](beast::error_code) {
        if (*poll) (*poll)();
      });
    };
    (*poll)();
  });
}

}  // namespace cranio::server
