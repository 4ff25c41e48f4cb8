// The control thread of a session: one cycle every 10 ms owns the hardware, perception and
// executor instances — hardware cycle, perception step, executor step, safety monitors, next
// command — and nothing else touches them. Commands come in through atomics, telemetry goes
// out through a single-producer ring (1024 frames, 10 s) the loop never waits on (a full ring drops the frame and
// counts it). Every fault ends in hardware.safe_stop and a stated reason.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "plugin_host/plugin_host.h"

namespace cranio::session {

enum class LoopState : int { kIdle, kRunning, kPaused, kDone, kAborted, kFault };
const char* to_string(LoopState s);

struct LoopLimits {
  double max_force_n = 60;            // |F| of any sample above this trips
  double max_target_speed_mm_s = 20;  // the commanded TCP may not jump faster than this
  int stale_cycles = 3;               // feedback sequence not advancing for this many cycles trips
  // Depth guard: no target may lie below this along n̂ (base frame, n̂ · p_mm). −inf: off.
  double depth_floor_mm = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d depth_axis = Eigen::Vector3d::UnitZ();  // n̂, base frame
  // Once breakthrough is latched the floor moves with δ (T_mod = T_aux + δ), but never by
  // more than this: a larger |δ| means the perception or registration is wrong.
  double max_delta_mm = 3.0;
  // Measured joint positions beyond ±these trip (iiwa 14 limits less a margin). Empty: off.
  std::vector<double> joint_limit_rad;
};

struct LoopOptions {
  bool realtime = true;  // false: run cycles back to back (simulation, tests, experiments)
  double speed = 1.0;    // realtime only: cycles per 10 ms of wall time (a simulation may hurry)
  double spindle_rpm = 40000;
  int max_cycles = 10'000'000;
};

// One frame per cycle, plain data: what the live view shows and what the recorder writes
// (the raw samples the perception saw, so a recording replays to the same decisions).
struct TelemetryFrame {
  static constexpr size_t kMaxWrench = 32;   // F/T samples per cycle kept (3.2 kHz)
  static constexpr size_t kMaxAudio = 1024;  // audio samples per cycle kept (102 kHz)
  uint64_t cycle = 0;
  double time_s = 0;
  bool paused = false;                    // nothing was sensed or commanded for the plan
  std::array<double, 7> tcp{}, target{};  // x y z mm, qw qx qy qz
  std::array<double, 7> joints_rad{};
  double feed_mm_s = 0, progress = 0, force_n = 0, sound_rms = 0;
  double perception_progress = 0;  // the ξ the perception was given this cycle
  uint32_t wrench_count = 0, audio_count = 0;
  bool samples_truncated = false;  // more samples came than a frame keeps
  double wrench_rate_hz = 0, audio_rate_hz = 0;
  std::array<std::array<double, 6>, kMaxWrench> wrench{};
  std::array<float, kMaxAudio> audio{};
  int32_t phase = 0, state = -1, locked = 0, breakthrough = 0;
  std::array<double, 5> raw{}, belief{};
  std::array<double, 3> delta_mm{};
  double lateness_ms = 0;  // how late this cycle started against its 10 ms slot
};

struct LoopStats {
  uint64_t cycles = 0, dropped_frames = 0;
  double lateness_p99_ms = 0, lateness_max_ms = 0;
  bool realtime_priority = false;  // the thread ran SCHED_FIFO
};

class ControlLoop {
 public:
  // perception may be null (an open-loop executor). The instances must outlive the loop.
  ControlLoop(plugins::PluginInstance& hardware, plugins::PluginInstance* perception,
              plugins::PluginInstance& executor, const LoopLimits& limits,
              const LoopOptions& options);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  void start();  // the hardware must be started already
  // Any thread, any time: effective at the next cycle (≤ 10 ms).
  // estop returns the cycle in flight when it was asked for.
  uint64_t estop() {
    estop_.store(true, std::memory_order_release);
    return cycle_now_.load(std::memory_order_acquire);
  }
  void abort() { abort_.store(true, std::memory_order_release); }
  void pause() { pause_.store(true, std::memory_order_release); }
  void resume() { pause_.store(false, std::memory_order_release); }
  void join();

  LoopState state() const { return state_.load(std::memory_order_acquire); }
  uint64_t cycle_now() const { return cycle_now_.load(std::memory_order_acquire); }
  // The cycle in which the loop stopped (a trip, an abort, the end).
  uint64_t stopped_at_cycle() const { return stopped_at_.load(std::memory_order_acquire); }
  // Valid once state() is kFault or kAborted.
  std::string reason() const;
  bool pop(TelemetryFrame* frame) { return ring_.pop(*frame); }
  LoopStats stats() const;  // after join()

 private:
  void run();
  void trip(LoopState final_state, const char* what, const char* detail);

  plugins::PluginInstance& hardware_;
  plugins::PluginInstance* perception_;
  plugins::PluginInstance& executor_;
  LoopLimits limits_;
  LoopOptions options_;
  std::atomic<LoopState> state_{LoopState::kIdle};
  std::atomic<bool> estop_{false}, abort_{false}, pause_{false};
  std::atomic<uint64_t> cycle_now_{0}, stopped_at_{0};
  std::array<char, 600> reason_{};
  boost::lockfree::spsc_queue<TelemetryFrame, boost::lockfree::capacity<1024>> ring_;
  std::thread thread_;
  // Owned by the control thread; sized before it starts.
  std::vector<double> wrench_;
  std::vector<float> audio_;
  std::array<uint32_t, 2001> lateness_hist_{};  // 0.01 ms bins, the last one open-ended
  double lateness_max_ms_ = 0;
  bool realtime_priority_ = false;
  uint64_t cycles_ = 0, dropped_ = 0;
  double last_progress_ = 0;
  int last_phase_ = CRANIO_PHASE_IDLE;
  TelemetryFrame frame_;
};

}  // namespace cranio::session
