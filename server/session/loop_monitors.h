// The control loop's safety monitors as plain functions of one cycle's data: what the hardware
// reported, what perception said, what the executor commanded. Each returns false and fills a
// Trip (what, detail) when the session must stop; none allocates, locks or waits, so the
// control thread calls them every cycle. Every comparison is written so that NaN fails it
// (`!(x <= limit)`, never `x > limit`): a non-finite value is a fault, never a pass.
// docs/execution.md lists each monitor with what it checks.
#pragma once

#include <cranio/plugin.h>

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace cranio::session {

struct LoopLimits {
  double max_force_n = 60;            // |F| of any sample above this trips
  double max_target_speed_mm_s = 20;  // the commanded TCP may not jump faster than this
  // The commanded tool orientation may not turn faster than this (a flipped or wild
  // quaternion). The planned spiral turns at v/R ≈ 12°/s at 2 mm/s on R = 10 mm.
  double max_target_angular_rate_deg_s = 90;
  // The measured TCP may not stay farther than this from the previous cycle's target for
  // tracking_cycles cycles in a row (a servo, a drive or the registration gone wrong).
  double max_tracking_error_mm = 5;
  int tracking_cycles = 5;
  int stale_cycles = 3;  // feedback sequence not advancing for this many cycles trips
  // Depth guard: no target may lie below this along n̂ (base frame, n̂ · p_mm). −inf: off.
  double depth_floor_mm = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d depth_axis = Eigen::Vector3d::UnitZ();  // n̂, base frame
  // Once breakthrough is latched the floor moves with δ (T_mod = T_aux + δ), but never by
  // more than this: a larger |δ| means the perception or registration is wrong.
  double max_delta_mm = 3.0;
  // Measured joint positions beyond ±these trip (iiwa 14 limits less a margin). A session
  // never arms without them.
  std::vector<double> joint_limit_rad;
  // One plugin call (hardware cycle, perception step, executor step) longer than this trips;
  // a call that never returns is caught by the loop's watchdog thread.
  double plugin_budget_ms = 50;
  // Which clock the budget runs on. A real robot does not wait: the wall clock. A simulation
  // waits for the machine: a loaded machine that stalls the whole process for a second is not
  // a plugin that hangs, so there the budget runs on the control thread's CPU time (a call
  // that spins), with the wall clock only as a backstop (hang_wall_ms) for a call that blocks.
  bool budget_on_thread_cpu = false;
  double hang_wall_ms = 10'000;
};

// Why a monitor stopped the loop: a static description and a formatted detail.
struct Trip {
  const char* what = nullptr;
  std::array<char, 160> detail{};
};

// Sums over one cycle's raw samples.
struct SampleSummary {
  double force_max_n = 0;
  double force_mean_n = 0;
  double sound_sq = 0;  // Σ audio², for the RMS
};

class LoopMonitors {
 public:
  explicit LoopMonitors(const LoopLimits& limits) : limits_(limits) {}

  // Counts and buffers, finite time/joints/pose, unit quaternion, sequence advancing, joint
  // limits. `cycle` is the loop's cycle index (the first one has no previous sequence).
  bool check_feedback(const CranioHardwareFeedback& fb, uint64_t wrench_capacity,
                      uint64_t audio_capacity, uint64_t cycle, Trip* trip);
  // Every force sample finite and within the limit, every audio sample finite.
  bool check_samples(const CranioHardwareFeedback& fb, SampleSummary* out, Trip* trip) const;
  // A state in 0..4, a finite posterior and belief.
  bool check_perception(const CranioPerceptionOutput& po, Trip* trip) const;
  // The executor's target: finite, unit quaternion, finite feed within the speed limit,
  // translational and angular rate, δ bound, depth floor; and the measured TCP tracking the
  // previous target. Remembers this target for the next cycle.
  bool check_command(const CranioExecutorOutput& eo, const CranioPose& measured, double dt_s,
                     Trip* trip);
  const LoopLimits& limits() const { return limits_; }

 private:
  LoopLimits limits_;
  uint64_t last_sequence_ = 0;
  int stale_ = 0, off_track_ = 0;
  bool have_target_ = false;
  Eigen::Vector3d last_target_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond last_q_ = Eigen::Quaterniond::Identity();
};

}  // namespace cranio::session
