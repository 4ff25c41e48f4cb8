#include "store/robot_lease.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>

#include <fstream>
#include <random>

#include "log.h"
#include "util/clock.h"

namespace cranio::server {
namespace {

std::string first_line(const char* file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  return line.substr(0, 12);
}

// host/machine/boot:pid:tag — the part before the first ':' names this machine and boot, so
// that a holder's process can be looked up only where its pid means something.
std::string make_holder() {
  char host[128] = {};
  ::gethostname(host, sizeof host - 1);
  std::random_device rd;
  char tag[9];
  std::snprintf(tag, sizeof tag, "%08x", rd());
  return std::string(host) + "/" + first_line("/etc/machine-id") + "/" +
         first_line("/proc/sys/kernel/random/boot_id") + ":" + std::to_string(::getpid()) + ":" +
         tag;
}

// `ago` before now in utc_now_iso8601's fixed-width form: the store compares times as text.
std::string iso_ago(std::chrono::seconds ago) {
  return utc_iso8601(unix_time_ms() - std::chrono::milliseconds(ago).count());
}

}  // namespace

RobotLease::RobotLease(storage::Database& db, std::string robot_id,
                       std::function<void()> every_renewal)
    : db_(db),
      robot_id_(std::move(robot_id)),
      holder_(make_holder()),
      every_renewal_(std::move(every_renewal)) {
  if (!try_take()) {
    std::string who = "?", seen = "?";
    db_.with([&](storage::Database& d) {
      auto st = d.prepare("SELECT holder, heartbeat_at FROM robot_leases WHERE robot_id = ?");
      st.bind(1, robot_id_);
      if (st.step()) who = st.column_text(0), seen = st.column_text(1);
    });
    throw RobotLeaseError("robot '" + robot_id_ + "' is driven by another craniod (" + who +
                          ", last seen " + seen + "): one craniod per robot; give this one its " +
                          "own --robot-id, or stop the other (its lease lapses " +
                          std::to_string(kStaleAfter.count()) + " s after it stops)");
  }
  last_renewed_ = std::chrono::steady_clock::now();
  thread_ = std::thread([this] { renew_loop(); });
  watchdog_ = std::thread([this] { watchdog_loop(); });
}

RobotLease::~RobotLease() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (watchdog_.joinable()) watchdog_.join();
  try {
    db_.with([&](storage::Database& d) {
      d.prepare("DELETE FROM robot_leases WHERE robot_id = ? AND holder = ?")
          .bind(1, robot_id_)
          .bind(2, holder_)
          .run();
    });
  } catch (const std::exception& e) {
    log::warn("robot_lease.release_failed", {{"robot_id", robot_id_}, {"reason", e.what()}});
  }
}

std::optional<std::string> RobotLease::lost() const {
  std::lock_guard lock(mutex_);
  return lost_;
}

// Free or stale: one statement, so two craniods starting together cannot both take it. Held
// by a process of this machine and boot that no longer runs (a crash, then systemd's restart):
// taken over at once rather than after kStaleAfter.
bool RobotLease::try_take() {
  return db_.with([&](storage::Database& d) {
    const std::string now = utc_now_iso8601();
    d.prepare(
         "INSERT INTO robot_leases(robot_id, holder, acquired_at, heartbeat_at) VALUES(?,?,?,?) "
         "ON CONFLICT(robot_id) DO UPDATE SET holder = excluded.holder, acquired_at = "
         "excluded.acquired_at, heartbeat_at = excluded.heartbeat_at WHERE "
         "robot_leases.heartbeat_at < ?")
        .bind(1, robot_id_)
        .bind(2, holder_)
        .bind(3, now)
        .bind(4, now)
        .bind(5, iso_ago(kStaleAfter))
        .run();
    if (d.changes() == 1) return true;
    auto st = d.prepare("SELECT holder FROM robot_leases WHERE robot_id = ?");
    st.bind(1, robot_id_);
    if (!st.step()) return false;
    const std::string old = st.column_text(0);
    const std::string host = holder_.substr(0, holder_.find(':') + 1);
    if (old.rfind(host, 0) != 0) return false;
    const pid_t pid = static_cast<pid_t>(std::atoll(old.c_str() + host.size()));
    if (pid <= 0 || pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) return false;
    d.prepare(
         "UPDATE robot_leases SET holder = ?, acquired_at = ?, heartbeat_at = ? "
         "WHERE robot_id = ? AND holder = ?")
        .bind(1, holder_)
        .bind(2, now)
        .bind(3, now)
        .bind(4, robot_id_)
        .bind(5, old)
        .run();
    return d.changes() == 1;
  });
}

bool RobotLease::renew() {
  return db_.with([&](storage::Database& d) {
    d.prepare("UPDATE robot_leases SET heartbeat_at = ? WHERE robot_id = ? AND holder = ?")
        .bind(1, utc_now_iso8601())
        .bind(2, robot_id_)
        .bind(3, holder_)
        .run();
    return d.changes() == 1;
  });
}

void RobotLease::set_fence(std::function<void(const std::string&)> fence) {
  std::lock_guard lock(mutex_);
  fence_ = std::move(fence);
}

// Under mutex_. Fenced before another craniod may take the lease (kFenceAfter < kStaleAfter):
// then at most one of them drives the robot. Taken by another: fenced for good.
void RobotLease::judge(std::chrono::steady_clock::time_point now, const std::string& problem) {
  const bool fenced = taken_by_other_ || now - last_renewed_ >= kFenceAfter;
  if (fenced && !lost_) {
    lost_ = (problem.empty() ? "the robot lease was not renewed for " +
                                   std::to_string(kFenceAfter.count()) + " s"
                             : problem) +
            ": the robot is stopped and no session may start" +
            (taken_by_other_ ? " until this craniod restarts" : " until the store answers");
    log::error("robot_lease.lost", {{"robot_id", robot_id_}, {"reason", *lost_}});
    if (fence_) fence_(*lost_);  // under mutex_: set_fence(nullptr) waits for it
  } else if (!fenced && lost_) {
    lost_.reset();
    log::info("robot_lease.renewed", {{"robot_id", robot_id_}});
  }
}

// The fence's own clock: a renewal stuck in the store (a dead network, the store's mutex held)
// must not delay it past kFenceAfter.
void RobotLease::watchdog_loop() {
  std::unique_lock lock(mutex_);
  while (!wake_.wait_for(lock, std::chrono::seconds(1), [&] { return stopping_; }))
    judge(std::chrono::steady_clock::now(), "");
}

void RobotLease::renew_loop() {
  using Clock = std::chrono::steady_clock;
  std::unique_lock lock(mutex_);
  while (!wake_.wait_for(lock, kRenewEvery, [&] { return stopping_; })) {
    lock.unlock();
    // The time the row will say, taken before the statement: what the fence must count from.
    const auto attempt = Clock::now();
    std::string problem;
    bool renewed = false;
    try {
      renewed = renew();
      if (!renewed) problem = "the lease of robot '" + robot_id_ + "' was taken by another craniod";
    } catch (const std::exception& e) {
      problem = std::string("the robot lease could not be renewed: ") + e.what();
    }
    lock.lock();
    if (renewed) last_renewed_ = attempt;
    if (!renewed && problem.find("taken by another") != std::string::npos) taken_by_other_ = true;
    judge(Clock::now(), problem);
    if (!renewed && !lost_)
      log::warn("robot_lease.renew_failed", {{"robot_id", robot_id_}, {"reason", problem}});
    lock.unlock();
    // Only after the fence's decision, and only with a store that answers.
    if (renewed && every_renewal_) {
      try {
        every_renewal_();
      } catch (const std::exception& e) {
        log::warn("robot_lease.sync_failed", {{"reason", e.what()}});
      }
    }
    lock.lock();
  }
}

}  // namespace cranio::server
