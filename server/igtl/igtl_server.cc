#include "igtl/igtl_server.h"

#include <array>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <set>

#include "igtl/igtl_messages.h"
#include "log.h"

namespace cranio::server {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

namespace {

constexpr auto kPosePeriod = std::chrono::milliseconds(20);  // 50 Hz
constexpr size_t kMaxUnsentBytes = 4u << 20;                 // then the client is dropped
constexpr size_t kMaxPendingMessages = 1024;                 // events between two ticks
constexpr size_t kHeaderBytes = 58;                          // protocol v1–v3 header
constexpr size_t kMaxClients = 8;       // navigation workstations; more are refused at once
constexpr size_t kMaxTypesLogged = 16;  // per client: a flood of new types is not logged
constexpr auto kAcceptRetry = std::chrono::milliseconds(100);  // after EMFILE and the like

uint64_t big_endian(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

std::string field(const uint8_t* p, size_t n) {
  size_t len = 0;
  while (len < n && p[len] != 0) ++len;
  return {reinterpret_cast<const char*>(p), len};
}

Eigen::Isometry3d pose(const std::array<double, 7>& x) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(x[3], x[4], x[5], x[6]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(x[0], x[1], x[2]);
  return T;
}

std::vector<Eigen::Vector3d> positions(const std::vector<planning::Waypoint>& path) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(path.size());
  for (const auto& w : path) out.push_back(w.position_mm);
  return out;
}

}  // namespace

struct IgtlServer::Client {
  explicit Client(tcp::socket s) : socket(std::move(s)) {}
  tcp::socket socket;
  std::string remote;
  std::deque<Bytes> out;
  size_t unsent_bytes = 0;
  bool writing = false, closed = false;
  std::array<uint8_t, kHeaderBytes> header{};
  std::array<uint8_t, 4096> scratch{};
  std::set<std::string> told;  // message types already logged as ignored
};

IgtlServer::IgtlServer(const std::string& address, uint16_t port)
    : acceptor_(io_), timer_(io_), accept_retry_(io_) {
  boost::system::error_code ec;
  const auto ip = asio::ip::make_address(address, ec);
  if (ec) throw std::runtime_error("OpenIGTLink: '" + address + "' is not an IP address");
  const tcp::endpoint at(ip, port);
  const std::string where = address + ":" + std::to_string(port);
  acceptor_.open(at.protocol(), ec);
  if (!ec) acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(at, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("OpenIGTLink: cannot listen on " + where + ": " + ec.message());
  bound_port_ = acceptor_.local_endpoint().port();
  last_status_ =
      igtl_messages::status("Cranio", igtl_messages::status_code("idle", ""), "idle", "");
  accept();
  timer_.expires_after(kPosePeriod);
  timer_.async_wait([this](const boost::system::error_code& e) {
    if (!e) tick();
  });
  thread_ = std::thread([this] {
    for (;;) {
      try {
        io_.run();
        return;
      } catch (const std::exception& e) {
        log::error("igtl.handler_failed", {{"reason", e.what()}});
      }
    }
  });
}

IgtlServer::~IgtlServer() {
  stop();
}

void IgtlServer::stop() {
  if (!thread_.joinable()) return;
  asio::post(io_, [this] {
    stopping_ = true;
    boost::system::error_code ec;
    acceptor_.close(ec);
    timer_.cancel();
    accept_retry_.cancel();
    for (auto& c : std::vector(clients_)) drop(*c, "craniod is stopping");
  });
  // The handlers of the closed sockets run out; then run() returns.
  thread_.join();
}

size_t IgtlServer::client_count() const {
  std::lock_guard lock(mutex_);
  return clients_now_;
}

// ---- what sessions call (their threads) --------------------------------------------------

void IgtlServer::plan(int64_t session_id, const std::vector<planning::Waypoint>& main_path,
                      const std::vector<planning::Waypoint>& aux_path,
                      const Eigen::Isometry3d& T_base_model) {
  // Packed here, on the arming request's worker: a plan is thousands of points.
  Bytes main = igtl_messages::polyline("T_main", positions(main_path));
  Bytes aux = igtl_messages::polyline("T_aux", positions(aux_path));
  std::lock_guard lock(mutex_);
  session_id_ = session_id;
  live_ = false;
  tcp_base_.reset();
  T_model_base_ = T_base_model.inverse();
  plan_main_ = main;
  plan_aux_ = aux;
  queue(std::move(main));
  queue(std::move(aux));
}

void IgtlServer::tool(int64_t session_id, const std::array<double, 7>& tcp_base) {
  std::lock_guard lock(mutex_);
  if (session_id != session_id_) return;
  live_ = true;
  tcp_base_ = tcp_base;
}

void IgtlServer::state(int64_t session_id, const std::string& state, const std::string& reason) {
  const nlohmann::json j = {{"session_id", session_id}, {"state", state}, {"reason", reason}};
  Bytes status =
      igtl_messages::status("Cranio", igtl_messages::status_code(state, reason), state, reason);
  Bytes text = igtl_messages::text("CranioState", j.dump());
  std::lock_guard lock(mutex_);
  last_status_ = status;
  queue(std::move(status));
  queue(std::move(text));
}

void IgtlServer::event(int64_t session_id, const std::string& type, const nlohmann::json& details) {
  const nlohmann::json j = {{"session_id", session_id}, {"type", type}, {"details", details}};
  Bytes text = igtl_messages::text("CranioEvent", j.dump());
  std::lock_guard lock(mutex_);
  queue(std::move(text));
}

void IgtlServer::ended(int64_t session_id) {
  std::lock_guard lock(mutex_);
  if (session_id != session_id_) return;
  live_ = false;
  plan_main_.reset();  // a client connecting later is not shown a finished session's plan
  plan_aux_.reset();
}

void IgtlServer::queue(Bytes message) {
  if (pending_.size() >= kMaxPendingMessages) {
    pending_.pop_front();
    ++lost_messages_;
  }
  pending_.push_back(std::move(message));
}

// ---- the I/O thread ----------------------------------------------------------------------

void IgtlServer::accept() {
  acceptor_.async_accept([this](const boost::system::error_code& ec, tcp::socket s) {
    if (ec == asio::error::operation_aborted || stopping_) return;
    if (!ec) {
      auto c = std::make_shared<Client>(std::move(s));
      boost::system::error_code e;
      const auto peer = c->socket.remote_endpoint(e);
      c->remote = e ? "?" : peer.address().to_string() + ":" + std::to_string(peer.port());
      c->socket.set_option(tcp::no_delay(true), e);
      if (clients_.size() >= kMaxClients) {
        // Each client holds a descriptor the REST side (the e-stop) may need.
        log::warn("igtl.client_refused", {{"remote", c->remote}, {"clients", clients_.size()}});
        c->socket.close(e);
        return accept();
      }
      clients_.push_back(c);
      Bytes status, main, aux;
      {
        std::lock_guard lock(mutex_);
        clients_now_ = clients_.size();
        status = last_status_;
        main = plan_main_;
        aux = plan_aux_;
      }
      log::info("igtl.client_connected", {{"remote", c->remote}});
      // What a late viewer needs first: where things stand, and the plan.
      for (const Bytes& m : {status, main, aux})
        if (m) send(*c, m);
      read_header(c);
      accept();
      return;
    }
    // Out of descriptors, say: try again a little later instead of spinning on the error.
    log::warn("igtl.accept_failed", {{"reason", ec.message()}});
    accept_retry_.expires_after(kAcceptRetry);
    accept_retry_.async_wait([this](const boost::system::error_code& e) {
      if (!e && !stopping_) accept();
    });
  });
}

void IgtlServer::tick() {
  if (stopping_) return;
  timer_.expires_at(timer_.expiry() + kPosePeriod);
  if (timer_.expiry() < std::chrono::steady_clock::now())  // late: no burst to catch up
    timer_.expires_after(kPosePeriod);
  timer_.async_wait([this](const boost::system::error_code& e) {
    if (!e) tick();
  });
  std::deque<Bytes> pending;
  std::optional<Eigen::Isometry3d> T_model_tool;
  uint64_t lost = 0;
  {
    std::lock_guard lock(mutex_);
    pending.swap(pending_);
    if (live_ && tcp_base_) T_model_tool = T_model_base_ * pose(*tcp_base_);
    std::swap(lost, lost_messages_);
  }
  if (lost) log::warn("igtl.messages_lost", {{"count", lost}});
  if (clients_.empty()) return;
  Bytes tool;
  if (T_model_tool) tool = igtl_messages::transform("ToolTipToModel", *T_model_tool);
  for (auto& c : std::vector(clients_)) {
    for (const Bytes& m : pending) send(*c, m);
    if (tool) send(*c, tool);
  }
}

void IgtlServer::send(Client& c, const Bytes& message) {
  if (c.closed) return;
  if (c.unsent_bytes + message->size() > kMaxUnsentBytes) {
    drop(c, "too slow: 4 MiB unsent");
    return;
  }
  c.out.push_back(message);
  c.unsent_bytes += message->size();
  if (!c.writing) {
    for (auto& p : clients_)
      if (p.get() == &c) return write_next(p);
  }
}

void IgtlServer::write_next(const std::shared_ptr<Client>& c) {
  if (c->closed || c->out.empty()) {
    c->writing = false;
    return;
  }
  c->writing = true;
  Bytes m = c->out.front();  // held by the handler: drop() may clear the queue meanwhile
  asio::async_write(c->socket, asio::buffer(*m),
                    [this, c, m](const boost::system::error_code& ec, size_t) {
                      if (ec) return drop(*c, "write failed");
                      if (c->closed) return;
                      c->unsent_bytes -= m->size();
                      c->out.pop_front();
                      write_next(c);
                    });
}

void IgtlServer::read_header(const std::shared_ptr<Client>& c) {
  asio::async_read(
      c->socket, asio::buffer(c->header), [this, c](const boost::system::error_code& ec, size_t) {
        if (ec) return drop(*c, ec == asio::error::eof ? "disconnected" : "read failed");
        const uint64_t version = big_endian(c->header.data(), 2);
        if (version < 1 || version > 3) return drop(*c, "not an OpenIGTLink v1-v3 header");
        const std::string type = field(c->header.data() + 2, 12);
        const std::string device = field(c->header.data() + 14, 20);
        const uint64_t body_bytes = big_endian(c->header.data() + 42, 8);
        if (c->told.size() < kMaxTypesLogged && c->told.insert(type).second)
          log::warn("igtl.message_ignored",
                    {{"remote", c->remote},
                     {"type", type},
                     {"device", device},
                     {"reason", "craniod only streams; nothing it receives moves the robot"}});
        skip_body(c, body_bytes);
      });
}

void IgtlServer::skip_body(const std::shared_ptr<Client>& c, uint64_t left) {
  if (left == 0) return read_header(c);
  const size_t n = static_cast<size_t>(std::min<uint64_t>(left, c->scratch.size()));
  c->socket.async_read_some(asio::buffer(c->scratch.data(), n),
                            [this, c, left](const boost::system::error_code& ec, size_t got) {
                              if (ec) return drop(*c, "read failed");
                              skip_body(c, left - got);
                            });
}

void IgtlServer::drop(Client& c, const char* why) {
  if (c.closed) return;
  c.closed = true;
  boost::system::error_code ec;
  c.socket.shutdown(tcp::socket::shutdown_both, ec);
  c.socket.close(ec);
  c.out.clear();
  c.unsent_bytes = 0;
  std::erase_if(clients_, [&](const std::shared_ptr<Client>& p) { return p.get() == &c; });
  {
    std::lock_guard lock(mutex_);
    clients_now_ = clients_.size();
  }
  log::info("igtl.client_closed", {{"remote", c.remote}, {"reason", why}});
}

}  // namespace cranio::server
