// The control thread of a session: one cycle every 10 ms owns the hardware, perception and
// executor instances — hardware cycle, perception step, executor step, safety monitors, next
// command — and nothing else touches them. Commands come in through atomics, telemetry goes
// out through a single-producer ring (1024 frames, 10 s) the loop never waits on (a full ring
// drops the frame and counts it). Every fault ends in hardware.safe_stop and a stated reason:
// a monitor (loop_monitors.h), a failed or overrunning plugin call, an exception anywhere in
// the cycle. A watchdog thread catches a plugin call that never returns: it safe-stops the
// hardware from its own thread (the ABI allows it) and ends the loop in a fault.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <chrono>
#include <ctime>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "plugin_host/plugin_host.h"
#include "session/loop_monitors.h"

namespace cranio::session {

enum class LoopState : int { kIdle, kRunning, kPaused, kDone, kAborted, kFault };
const char* to_string(LoopState s);

struct LoopOptions {
  bool realtime = true;  // false: run cycles back to back (simulation, tests, experiments)
  double speed = 1.0;    // realtime only: cycles per 10 ms of wall time (a simulation may hurry)
  double spindle_rpm = 40000;
  // The spindle harmonic a thin plate of bone rings on (the simulator's 4th, docs/simulator.md),
  // measured each cycle for the executor's completion by sensing (ABI 1.4).
  int ring_harmonic = 4;
  int max_cycles = 10'000'000;
  // An e-stop latched outside the loop (the session's, raised before the loop may exist):
  // checked every cycle like the loop's own. May be null. Must outlive the loop.
  const std::atomic<bool>* estop_latch = nullptr;
  // The tool's turn about its axis chosen at arming (session/tool_twist_setup.h): the wrench
  // the perception sees is turned back into the plan's frame it was trained in.
  double tool_twist_rad = 0;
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
  int32_t pass = 0, contact = 0, sensed_free = 0;  // completion by sensing
  double arc_offset_max_mm = 0;
  int32_t refused_calls = 0;  // breakthrough calls the executor's gate refused (re-armed)
  bool rearmed = false;       // this cycle's perception step ran on a re-armed filter
  double lateness_ms = 0;     // how late this cycle started against its 10 ms slot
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
  // `reason` must have static storage (a string literal): the control thread reads it later.
  void abort(const char* reason = "aborted by the operator") {
    abort_reason_.store(reason, std::memory_order_relaxed);
    abort_.store(true, std::memory_order_release);
  }
  void pause() { pause_.store(true, std::memory_order_release); }
  void resume() { pause_.store(false, std::memory_order_release); }
  void join();
  // Waits up to `timeout` for the control thread to leave; false if it is stuck (in a plugin
  // call that never returns: the watchdog has tripped the loop and safe-stopped the hardware).
  bool wait_exit(std::chrono::milliseconds timeout) const;
  // Lets a stuck control thread go (detached); its instances must then never be destroyed.
  void abandon();

  LoopState state() const { return state_.load(std::memory_order_acquire); }
  uint64_t cycle_now() const { return cycle_now_.load(std::memory_order_acquire); }
  // The cycle in which the loop stopped (a trip, an abort, the end).
  uint64_t stopped_at_cycle() const { return stopped_at_.load(std::memory_order_acquire); }
  // Valid once state() is kFault or kAborted.
  std::string reason() const;
  bool pop(TelemetryFrame* frame) { return ring_.pop(*frame); }
  LoopStats stats() const;  // after join()

 private:
  enum class Call : int { kNone, kHardware, kPerception, kExecutor };
  void run();
  // Everything one cycle does; false when the loop must end (trip or done).
  bool cycle(int k, double lateness_ms);
  bool sense(Trip* trip);
  bool perceive(bool sensing, CranioPerceptionOutput* po, Trip* trip);
  bool execute(const CranioPerceptionOutput* po, CranioExecutorOutput* eo, Trip* trip);
  // The executor refused perception's lock: release it (ABI 1.2; a no-op for older plugins).
  bool rearm_perception(Trip* trip);
  void publish(int k, bool paused, bool sensing, double lateness_ms,
               const CranioPerceptionOutput& po, const CranioExecutorOutput& eo);
  // The first of the control thread and the watchdog to end the loop wins; the other's end
  // is ignored. The hardware is safe-stopped first.
  void end(LoopState final_state, const char* what, const char* detail);
  bool ended() const { return ended_.load(std::memory_order_acquire); }
  void enter(Call c);
  bool leave(Trip* trip);  // false: the call overran its budget
  int64_t cpu_now_ns() const;
  // The current call's overrun against the budget's clock (null: within it); `verb` names
  // "took" (returned) or "has not returned after" (watchdog).
  bool overran(int call, const char* verb, std::array<char, 160>* detail) const;
  void watchdog();

  plugins::PluginInstance& hardware_;
  plugins::PluginInstance* perception_;
  plugins::PluginInstance& executor_;
  LoopLimits limits_;
  LoopOptions options_;
  std::atomic<LoopState> state_{LoopState::kIdle};
  std::atomic<bool> estop_{false}, abort_{false}, pause_{false};
  std::atomic<const char*> abort_reason_{"aborted by the operator"};
  std::atomic<uint64_t> cycle_now_{0}, stopped_at_{0};
  std::atomic<bool> ended_{false}, exited_{false}, watchdog_stop_{false};
  std::atomic<int> in_call_{0};
  std::atomic<int64_t> call_started_ns_{0}, call_started_cpu_ns_{0};
  // The control thread's CPU clock, readable from the watchdog once set.
  clockid_t cpu_clock_{};
  std::atomic<bool> cpu_clock_ready_{false};
  std::array<char, 600> reason_{};
  boost::lockfree::spsc_queue<TelemetryFrame, boost::lockfree::capacity<1024>> ring_;
  std::thread thread_, watchdog_thread_;
  LoopMonitors monitors_;
  // Owned by the control thread; sized before it starts.
  std::vector<double> wrench_;
  std::vector<double> untwisted_wrench_;  // wrench_ in the plan's tool frame (tool_twist_rad)
  std::vector<float> audio_;
  std::array<uint32_t, 2001> lateness_hist_{};  // 0.01 ms bins, the last one open-ended
  double lateness_max_ms_ = 0;
  bool realtime_priority_ = false;
  uint64_t cycles_ = 0, dropped_ = 0;
  bool rearmed_ = false;  // rearm() called after the last executor step
  double last_progress_ = 0;
  int last_phase_ = CRANIO_PHASE_IDLE;
  TelemetryFrame frame_;
  // Per-cycle working state of the control thread.
  CranioHardwareCommand cmd_{};
  CranioHardwareFeedback fb_{};
  CranioError err_{};
  SampleSummary samples_;
};

}  // namespace cranio::session
