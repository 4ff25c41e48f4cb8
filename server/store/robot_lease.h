// One craniod per robot at a time, also when a fleet of craniods shares one store.
//
// A craniod drives one robot, named by its robot id (--robot-id). At start it takes that
// robot's lease row in the store (free, its own from before a crash, or stale: not renewed
// for kStaleAfter); a second craniod configured with the same id is refused at start, naming
// the holder. The lease is renewed every kRenewEvery by a thread of its own (never the control
// thread); a craniod whose lease was lost (the store was unreachable for longer than
// kStaleAfter and another took it) refuses new sessions. Within a craniod the session manager
// keeps one live session per robot, so together: one live session per robot id.
// Timestamps are the hosts' UTC clocks: a fleet's hosts must keep them in step (NTP).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "storage/database.h"

namespace cranio::server {

class RobotLeaseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RobotLease {
 public:
  static constexpr std::chrono::seconds kRenewEvery{2};
  static constexpr std::chrono::seconds kStaleAfter{15};

  // Takes the lease or throws RobotLeaseError naming who holds it; then renews it until
  // destroyed, and gives it back.
  RobotLease(storage::Database& db, std::string robot_id);
  ~RobotLease();
  RobotLease(const RobotLease&) = delete;
  RobotLease& operator=(const RobotLease&) = delete;

  const std::string& robot_id() const { return robot_id_; }
  const std::string& holder() const { return holder_; }
  // Empty while the lease is held; else why new sessions are refused.
  std::optional<std::string> lost() const;

 private:
  bool try_take();
  bool renew();
  void renew_loop();

  storage::Database& db_;
  const std::string robot_id_, holder_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::optional<std::string> lost_;
  std::thread thread_;
};

}  // namespace cranio::server
