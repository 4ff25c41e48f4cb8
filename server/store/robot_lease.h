// One craniod per robot at a time, also when a fleet of craniods shares one store.
//
// A craniod drives one robot, named by its robot id (--robot-id). At start it takes that
// robot's lease row in the store (free, stale — not renewed for kStaleAfter — or held by a
// process of this machine and boot that no longer runs); a second craniod configured with the
// same id is refused at start, naming the holder. The lease is renewed every kRenewEvery by a
// thread of its own (never the control thread). A holder that has not renewed for kFenceAfter
// (< kStaleAfter: the store unreachable, or another took it) fences itself before anyone may
// take over: it e-stops what runs (the fence callback) and refuses new sessions until a
// renewal succeeds again (never, once another craniod holds the lease). Within a craniod the
// session manager keeps one live session per robot, so together: one live session per robot
// id. Timestamps are the hosts' UTC clocks: a fleet's hosts must keep them in step (NTP).
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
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
  static constexpr std::chrono::seconds kFenceAfter{10};
  static constexpr std::chrono::seconds kStaleAfter{15};

  // Takes the lease or throws RobotLeaseError naming who holds it; then renews it until
  // destroyed, and gives it back. `every_renewal` runs on the lease's thread after each
  // attempt (work that follows the shared store: the token cache).
  RobotLease(storage::Database& db, std::string robot_id,
             std::function<void()> every_renewal = nullptr);
  ~RobotLease();
  RobotLease(const RobotLease&) = delete;
  RobotLease& operator=(const RobotLease&) = delete;

  const std::string& robot_id() const { return robot_id_; }
  const std::string& holder() const { return holder_; }
  // Empty while the lease is held; else why new sessions are refused.
  std::optional<std::string> lost() const;
  // Called (on the lease's thread) with the reason when the lease is lost: stop the robot.
  // Set to nullptr before what it calls is destroyed.
  void set_fence(std::function<void(const std::string&)> fence);

 private:
  bool try_take();
  bool renew();
  void renew_loop();
  void watchdog_loop();
  void judge(std::chrono::steady_clock::time_point now, const std::string& problem);

  storage::Database& db_;
  const std::string robot_id_, holder_;
  std::function<void()> every_renewal_;
  mutable std::mutex mutex_;  // stopping_, lost_, fence_
  std::condition_variable wake_;
  bool stopping_ = false, taken_by_other_ = false;
  std::optional<std::string> lost_;
  std::function<void(const std::string&)> fence_;
  std::chrono::steady_clock::time_point last_renewed_;  // under mutex_
  std::thread thread_, watchdog_;
};

}  // namespace cranio::server
