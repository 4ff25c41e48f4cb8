// The FRI client on a UDP socket: a receive thread answers every monitoring message at once
// through FriClient (replies never wait for the 10 ms control cycle) and runs the watchdog.
// The control side talks to it without ever blocking: try_status() and try_set_target() give
// up when the receive thread holds the state (a few microseconds), and the caller uses what it
// had — a repeated sequence counter then shows as stale feedback.
#pragma once

#include <atomic>
#include <mutex>
#include <thread>

#include "fri_client.h"

namespace cranio::fri {

class FriLink {
 public:
  // Binds UDP `port` on `address` (port 0: an ephemeral one, see port()). Throws
  // std::runtime_error naming the address if it cannot.
  FriLink(const std::string& address, uint16_t port, FriClient client);
  ~FriLink();
  FriLink(const FriLink&) = delete;
  FriLink& operator=(const FriLink&) = delete;

  uint16_t port() const { return port_; }
  bool try_status(ClientStatus* out) const;
  bool try_set_target(const Joints& q);
  // Hold still from the next reply on. Never blocks: the receive thread applies it.
  void request_hold() { hold_requested_.store(true); }

 private:
  void run();
  int fd_ = -1;
  uint16_t port_ = 0;
  mutable std::mutex mutex_;
  FriClient client_;
  std::atomic<bool> stop_{false}, hold_requested_{false};
  std::thread thread_;
};

}  // namespace cranio::fri
