#include "session/control_loop.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <pthread.h>
#include <sched.h>

#include <algorithm>

namespace cranio::session {

const char* to_string(LoopState s) {
  switch (s) {
    case LoopState::kIdle:
      return "idle";
    case LoopState::kRunning:
      return "running";
    case LoopState::kPaused:
      return "paused";
    case LoopState::kDone:
      return "done";
    case LoopState::kAborted:
      return "aborted";
    case LoopState::kFault:
      return "fault";
  }
  return "?";
}

namespace {

std::array<double, 7> seven(const CranioPose& p) {
  return {p.position_mm[0],     p.position_mm[1],     p.position_mm[2],    p.quaternion_wxyz[0],
          p.quaternion_wxyz[1], p.quaternion_wxyz[2], p.quaternion_wxyz[3]};
}

}  // namespace

ControlLoop::ControlLoop(plugins::PluginInstance& hardware, plugins::PluginInstance* perception,
                         plugins::PluginInstance& executor, const LoopLimits& limits,
                         const LoopOptions& options)
    : hardware_(hardware),
      perception_(perception),
      executor_(executor),
      limits_(limits),
      options_(options),
      wrench_(6 * 64),
      audio_(4096) {
  if (!hardware.hardware())
    throw std::invalid_argument(hardware.plugin().name + " is not a hardware plugin");
  if (perception && !perception->perception())
    throw std::invalid_argument(perception->plugin().name + " is not a perception plugin");
  if (!executor.executor())
    throw std::invalid_argument(executor.plugin().name + " is not an executor plugin");
}

ControlLoop::~ControlLoop() {
  abort();
  join();
}

void ControlLoop::start() {
  if (thread_.joinable()) throw std::logic_error("control loop already started");
  state_.store(LoopState::kRunning, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
}

void ControlLoop::join() {
  if (thread_.joinable()) thread_.join();
}

std::string ControlLoop::reason() const {
  const LoopState s = state();
  if (s != LoopState::kFault && s != LoopState::kAborted) return {};
  return std::string(reason_.data());
}

LoopStats ControlLoop::stats() const {
  LoopStats s;
  s.cycles = cycles_;
  s.dropped_frames = dropped_;
  s.lateness_max_ms = lateness_max_ms_;
  s.realtime_priority = realtime_priority_;
  uint64_t total = 0;
  for (uint32_t c : lateness_hist_) total += c;
  uint64_t seen = 0;
  for (size_t i = 0; i < lateness_hist_.size(); ++i) {
    seen += lateness_hist_[i];
    if (total && seen * 100 >= total * 99) {
      s.lateness_p99_ms = 0.01 * static_cast<double>(i);
      break;
    }
  }
  return s;
}

void ControlLoop::trip(LoopState final_state, const char* what, const char* detail) {
  CranioError err{};
  hardware_.hardware()->safe_stop(hardware_.get(), &err);  // first: stop the tool
  stopped_at_.store(cycle_now_.load(std::memory_order_relaxed), std::memory_order_release);
  std::snprintf(reason_.data(), reason_.size(), "%s%s%s", what, detail && *detail ? ": " : "",
                detail ? detail : "");
  state_.store(final_state, std::memory_order_release);
}

void ControlLoop::run() {
  using clock = std::chrono::steady_clock;
  if (options_.realtime) {
    // Real-time scheduling when the system allows it (root or CAP_SYS_NICE; an rtprio limit):
    // the loop then preempts the HTTP threads instead of sharing the cores with them.
    sched_param sp{};
    sp.sched_priority = 80;
    realtime_priority_ = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  }
  const auto period = std::chrono::microseconds(
      static_cast<int64_t>(10'000 / std::clamp(options_.speed, 0.1, 100.0)));
  const CranioHardwareApi* hw = hardware_.hardware();
  const CranioPerceptionApi* pc = perception_ ? perception_->perception() : nullptr;
  const CranioExecutorApi* ex = executor_.executor();
  CranioError err{};
  if (pc && pc->reset(perception_->get(), &err) != CRANIO_OK)
    return trip(LoopState::kFault, "perception reset failed", err.message);

  CranioHardwareCommand cmd{};
  cmd.struct_size = sizeof cmd;
  cmd.active = 0;
  CranioHardwareFeedback fb{};
  fb.struct_size = sizeof fb;
  fb.wrench = wrench_.data();
  fb.wrench_capacity = wrench_.size() / 6;
  fb.audio = audio_.data();
  fb.audio_capacity = audio_.size();
  uint64_t last_sequence = 0;
  int stale = 0;
  bool have_target = false;
  Eigen::Vector3d last_target = Eigen::Vector3d::Zero();
  auto next = clock::now();
  for (int k = 0; k < options_.max_cycles; ++k) {
    cycle_now_.store(static_cast<uint64_t>(k), std::memory_order_release);
    double lateness_ms = 0;
    if (options_.realtime) {
      next += period;
      std::this_thread::sleep_until(next);
      lateness_ms = std::chrono::duration<double, std::milli>(clock::now() - next).count();
      const size_t bin = std::min<size_t>(lateness_hist_.size() - 1,
                                          static_cast<size_t>(std::max(0.0, lateness_ms) * 100));
      ++lateness_hist_[bin];
      lateness_max_ms_ = std::max(lateness_max_ms_, lateness_ms);
    }
    if (estop_.load(std::memory_order_acquire))
      return trip(LoopState::kAborted, "emergency stop", nullptr);
    if (abort_.load(std::memory_order_acquire))
      return trip(LoopState::kAborted, "aborted by the operator", nullptr);
    const bool paused = pause_.load(std::memory_order_acquire);
    state_.store(paused ? LoopState::kPaused : LoopState::kRunning, std::memory_order_release);
    if (paused) cmd.active = 0;  // hold where it is; the executor does not advance

    fb.wrench_count = fb.audio_count = 0;
    if (hw->cycle(hardware_.get(), &cmd, &fb, &err) != CRANIO_OK)
      return trip(LoopState::kFault, "hardware cycle failed", err.message);
    if (!fb.healthy) return trip(LoopState::kFault, "hardware reports a fault", err.message);
    if (k > 0 && fb.sequence == last_sequence) {
      if (++stale >= limits_.stale_cycles)
        return trip(LoopState::kFault, "sensor feedback is stale", nullptr);
    } else {
      stale = 0;
    }
    last_sequence = fb.sequence;
    for (size_t j = 0; j < limits_.joint_limit_rad.size() && j < CRANIO_NUM_JOINTS; ++j)
      if (std::abs(fb.joint_position_rad[j]) > limits_.joint_limit_rad[j]) {
        char d[80];
        std::snprintf(d, sizeof d, "joint %zu at %.1f deg beyond ±%.1f deg", j + 1,
                      fb.joint_position_rad[j] * 180 / M_PI,
                      limits_.joint_limit_rad[j] * 180 / M_PI);
        return trip(LoopState::kFault, "joint limit", d);
      }
    double force_max = 0, sound_sq = 0;
    for (uint64_t i = 0; i < fb.wrench_count; ++i) {
      const double* w = fb.wrench + 6 * i;
      force_max = std::max(force_max, std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]));
    }
    for (uint64_t i = 0; i < fb.audio_count; ++i) sound_sq += double(fb.audio[i]) * fb.audio[i];
    if (force_max > limits_.max_force_n) {
      char d[64];
      std::snprintf(d, sizeof d, "%.1f N > %.1f N", force_max, limits_.max_force_n);
      return trip(LoopState::kFault, "force limit", d);
    }

    const double sent_progress = cmd.active ? last_progress_ : 0;
    CranioPerceptionOutput po{};
    po.struct_size = sizeof po;
    po.state = CRANIO_STATE_AIR;
    CranioExecutorOutput eo{};
    eo.struct_size = sizeof eo;
    // The perception starts with T_main (at the bone surface), as in training: the approach
    // through air from wherever the tool was would shift its depth prior.
    const bool sensing = pc && last_phase_ != CRANIO_PHASE_IDLE;
    if (!paused) {
      if (sensing) {
        CranioSensorFrame f{};
        f.struct_size = sizeof f;
        f.time_s = fb.time_s;
        f.wrench = fb.wrench;
        f.wrench_count = fb.wrench_count;
        f.wrench_rate_hz = fb.wrench_rate_hz;
        f.audio = fb.audio;
        f.audio_count = fb.audio_count;
        f.audio_rate_hz = fb.audio_rate_hz;
        f.progress = sent_progress;
        f.T_base_tcp = fb.T_base_tcp;
        if (pc->step(perception_->get(), &f, &po, &err) != CRANIO_OK)
          return trip(LoopState::kFault, "perception failed", err.message);
      }
      CranioExecutorInput in{};
      in.struct_size = sizeof in;
      in.time_s = fb.time_s;
      in.dt_s = 0.01;
      in.T_base_tcp = fb.T_base_tcp;
      in.perception = pc ? &po : nullptr;  // AIR until sensing starts
      if (ex->step(executor_.get(), &in, &eo, &err) != CRANIO_OK)
        return trip(LoopState::kFault, "executor failed", err.message);
      last_progress_ = eo.progress;
      last_phase_ = eo.phase;
      const Eigen::Vector3d target(eo.T_base_tcp_target.position_mm[0],
                                   eo.T_base_tcp_target.position_mm[1],
                                   eo.T_base_tcp_target.position_mm[2]);
      if (!target.allFinite())
        return trip(LoopState::kFault, "executor commanded a non-finite target", nullptr);
      if (have_target && (target - last_target).norm() / 0.01 > limits_.max_target_speed_mm_s) {
        char d[64];
        std::snprintf(d, sizeof d, "%.1f mm/s > %.1f mm/s", (target - last_target).norm() / 0.01,
                      limits_.max_target_speed_mm_s);
        return trip(LoopState::kFault, "target speed limit", d);
      }
      double floor_mm = limits_.depth_floor_mm;
      if (eo.breakthrough) {
        const Eigen::Vector3d delta(eo.delta_mm[0], eo.delta_mm[1], eo.delta_mm[2]);
        if (!(delta.norm() <= limits_.max_delta_mm)) {
          char d[64];
          std::snprintf(d, sizeof d, "|delta| %.2f mm > %.2f mm", delta.norm(),
                        limits_.max_delta_mm);
          return trip(LoopState::kFault, "compensation out of range", d);
        }
        floor_mm += std::min(0.0, delta.dot(limits_.depth_axis));
      }
      if (target.dot(limits_.depth_axis) < floor_mm) {
        char d[96];
        std::snprintf(d, sizeof d, "target %.2f mm below the floor along n",
                      floor_mm - target.dot(limits_.depth_axis));
        return trip(LoopState::kFault, "depth guard", d);
      }
      have_target = true;
      last_target = target;
      cmd.active = 1;
      cmd.T_base_tcp = eo.T_base_tcp_target;
      cmd.feed_mm_s = eo.feed_mm_s;
      cmd.spindle_rpm = eo.phase == CRANIO_PHASE_DONE || eo.phase == CRANIO_PHASE_RETRACT
                            ? 0
                            : options_.spindle_rpm;
    }
    // Filled in place: a frame is several kilobytes and this thread must not copy it twice.
    TelemetryFrame& t = frame_;
    t.cycle = static_cast<uint64_t>(k);
    t.time_s = fb.time_s;
    t.paused = paused;
    for (int i = 0; i < 7; ++i) t.joints_rad[size_t(i)] = fb.joint_position_rad[i];
    t.perception_progress = sent_progress;
    t.wrench_count = static_cast<uint32_t>(std::min<uint64_t>(fb.wrench_count, t.kMaxWrench));
    t.audio_count = static_cast<uint32_t>(std::min<uint64_t>(fb.audio_count, t.kMaxAudio));
    t.samples_truncated = fb.wrench_count > t.kMaxWrench || fb.audio_count > t.kMaxAudio;
    t.wrench_rate_hz = fb.wrench_rate_hz;
    t.audio_rate_hz = fb.audio_rate_hz;
    for (uint32_t i = 0; i < t.wrench_count; ++i)
      std::copy_n(fb.wrench + 6 * i, 6, t.wrench[i].begin());
    std::copy_n(fb.audio, t.audio_count, t.audio.begin());
    t.tcp = seven(fb.T_base_tcp);
    t.target = seven(cmd.T_base_tcp);
    t.feed_mm_s = cmd.feed_mm_s;
    t.progress = eo.progress;
    t.force_n = force_max;
    t.sound_rms = fb.audio_count ? std::sqrt(sound_sq / double(fb.audio_count)) : 0;
    t.phase = eo.phase;
    t.state = sensing && !paused ? po.state : -1;
    t.locked = po.locked;
    t.breakthrough = eo.breakthrough;
    for (int i = 0; i < 5; ++i) {
      t.raw[size_t(i)] = po.raw_posterior[i];
      t.belief[size_t(i)] = po.belief[i];
    }
    for (int i = 0; i < 3; ++i) t.delta_mm[size_t(i)] = eo.delta_mm[i];
    t.lateness_ms = lateness_ms;
    if (!ring_.push(t)) ++dropped_;
    ++cycles_;
    if (!paused && eo.phase == CRANIO_PHASE_DONE) {
      hw->safe_stop(hardware_.get(), &err);
      stopped_at_.store(static_cast<uint64_t>(k), std::memory_order_release);
      state_.store(LoopState::kDone, std::memory_order_release);
      return;
    }
  }
  trip(LoopState::kFault, "cycle budget exhausted", nullptr);
}

}  // namespace cranio::session
