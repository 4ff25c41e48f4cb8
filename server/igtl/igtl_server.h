// craniod's OpenIGTLink server (protocol v2, Debian's libopenigtlink): a navigation workstation
// — 3D Slicer's OpenIGTLinkIF — connects as a client and is shown what the robot does.
//
//   TRANSFORM ToolTipToModel  the tool tip in the model (CT) frame, 50 Hz while a session lives
//   POLYDATA  T_main, T_aux   the armed plan as polylines (on arming and on connect)
//   STATUS    Cranio          the session state (code OK, or PANICK for an e-stop, or an error)
//   STRING    CranioEvent     each session event as JSON (breakthrough, completion pass, …)
//
// Coordinates are sent in RAS (Slicer's world): the model frame is DICOM LPS, so x and y are
// negated on the way out. It accepts nothing: every incoming message is read, logged once per
// type and client, and dropped — no message moves the robot.
//
// Threads: one I/O thread of its own (Boost.Asio) accepts, writes and reads. The session's
// pump only copies the latest pose or an event under a short mutex; a client that cannot keep
// up (4 MiB unsent) is disconnected, never waited for.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "session/navigation_feed.h"

namespace cranio::server {

class IgtlServer : public session::NavigationFeed {
 public:
  // Listens on address:port (port 0: any free port); throws std::runtime_error naming both
  // when it cannot.
  IgtlServer(const std::string& address, uint16_t port);
  ~IgtlServer() override;
  IgtlServer(const IgtlServer&) = delete;
  IgtlServer& operator=(const IgtlServer&) = delete;

  uint16_t bound_port() const { return bound_port_; }
  size_t client_count() const;
  // Closes every client and the listener; joins the I/O thread. Idempotent.
  void stop();

  void plan(int64_t session_id, const std::vector<planning::Waypoint>& main_path,
            const std::vector<planning::Waypoint>& aux_path,
            const Eigen::Isometry3d& T_base_model) override;
  void tool(int64_t session_id, const std::array<double, 7>& tcp_base) override;
  void state(int64_t session_id, const std::string& state, const std::string& reason) override;
  void event(int64_t session_id, const std::string& type, const nlohmann::json& details) override;
  void ended(int64_t session_id) override;

  using Bytes = std::shared_ptr<const std::vector<uint8_t>>;

 private:
  struct Client;
  void accept();
  void tick();
  void send(Client& c, const Bytes& message);
  void write_next(const std::shared_ptr<Client>& c);
  void read_header(const std::shared_ptr<Client>& c);
  void skip_body(const std::shared_ptr<Client>& c, uint64_t left);
  void drop(Client& c, const char* why);
  void queue(Bytes message);  // mutex_ held

  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer timer_, accept_retry_;
  uint16_t bound_port_ = 0;
  std::vector<std::shared_ptr<Client>> clients_;  // I/O thread only
  bool stopping_ = false;                         // I/O thread only
  std::thread thread_;

  // Written by sessions, read by the I/O thread.
  mutable std::mutex mutex_;
  int64_t session_id_ = 0;  // the session whose plan was given last
  bool live_ = false;       // poses stream from the first tool() until ended()
  Eigen::Isometry3d T_model_base_ = Eigen::Isometry3d::Identity();
  std::optional<std::array<double, 7>> tcp_base_;
  Bytes plan_main_, plan_aux_, last_status_;  // what a client gets on connect
  std::deque<Bytes> pending_;                 // STATUS / STRING not yet sent
  uint64_t lost_messages_ = 0;
  size_t clients_now_ = 0;
};

}  // namespace cranio::server
