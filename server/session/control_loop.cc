#include "session/control_loop.h"

#include "perception/tone_meter.h"
#include "robot/tool_twist.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>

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

using clock_type = std::chrono::steady_clock;

std::array<double, 7> seven(const CranioPose& p) {
  return {p.position_mm[0],     p.position_mm[1],     p.position_mm[2],    p.quaternion_wxyz[0],
          p.quaternion_wxyz[1], p.quaternion_wxyz[2], p.quaternion_wxyz[3]};
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(clock_type::now().time_since_epoch())
      .count();
}

const char* call_name(int c) {
  switch (c) {
    case 1:
      return "hardware cycle";
    case 2:
      return "perception step";
    case 3:
      return "executor step";
  }
  return "plugin call";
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
      monitors_(limits),
      wrench_(6 * 64),
      untwisted_wrench_(wrench_.size()),
      audio_(4096) {
  if (!hardware.hardware())
    throw std::invalid_argument(hardware.plugin().name + " is not a hardware plugin");
  if (perception && !perception->perception())
    throw std::invalid_argument(perception->plugin().name + " is not a perception plugin");
  if (!executor.executor())
    throw std::invalid_argument(executor.plugin().name + " is not an executor plugin");
  if (!(limits.plugin_budget_ms > 0)) throw std::invalid_argument("plugin_budget_ms must be > 0");
  if (limits.budget_on_thread_cpu && !(limits.hang_wall_ms > 0))
    throw std::invalid_argument("hang_wall_ms must be > 0");
}

ControlLoop::~ControlLoop() {
  abort();
  join();
}

void ControlLoop::start() {
  if (thread_.joinable()) throw std::logic_error("control loop already started");
  state_.store(LoopState::kRunning, std::memory_order_release);
  thread_ = std::thread([this] {
    if (limits_.budget_on_thread_cpu && pthread_getcpuclockid(pthread_self(), &cpu_clock_) == 0)
      cpu_clock_ready_.store(true, std::memory_order_release);
    try {
      run();
    } catch (const std::exception& e) {
      end(LoopState::kFault, "internal error in the control loop", e.what());
    } catch (...) {
      end(LoopState::kFault, "internal error in the control loop", "unknown exception");
    }
    exited_.store(true, std::memory_order_release);
  });
  watchdog_thread_ = std::thread([this] { watchdog(); });
}

void ControlLoop::join() {
  if (thread_.joinable()) thread_.join();
  watchdog_stop_.store(true, std::memory_order_release);
  if (watchdog_thread_.joinable()) watchdog_thread_.join();
}

bool ControlLoop::wait_exit(std::chrono::milliseconds timeout) const {
  if (!thread_.joinable()) return true;
  const auto until = clock_type::now() + timeout;
  while (!exited_.load(std::memory_order_acquire)) {
    if (clock_type::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

void ControlLoop::abandon() {
  if (thread_.joinable()) thread_.detach();
  watchdog_stop_.store(true, std::memory_order_release);
  if (watchdog_thread_.joinable()) watchdog_thread_.join();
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

void ControlLoop::end(LoopState final_state, const char* what, const char* detail) {
  bool expected = false;
  if (!ended_.compare_exchange_strong(expected, true, std::memory_order_acq_rel)) return;
  CranioError err{};
  hardware_.hardware()->safe_stop(hardware_.get(), &err);  // first: stop the tool
  stopped_at_.store(cycle_now_.load(std::memory_order_relaxed), std::memory_order_release);
  std::snprintf(reason_.data(), reason_.size(), "%s%s%s", what ? what : "",
                detail && *detail ? ": " : "", detail ? detail : "");
  state_.store(final_state, std::memory_order_release);
}

void ControlLoop::enter(Call c) {
  call_started_ns_.store(now_ns(), std::memory_order_relaxed);
  call_started_cpu_ns_.store(cpu_now_ns(), std::memory_order_relaxed);
  in_call_.store(static_cast<int>(c), std::memory_order_release);
}

int64_t ControlLoop::cpu_now_ns() const {
  if (!cpu_clock_ready_.load(std::memory_order_acquire)) return 0;
  timespec ts{};
  if (clock_gettime(cpu_clock_, &ts) != 0) return 0;  // the thread has exited
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

bool ControlLoop::overran(int call, const char* verb, std::array<char, 160>* detail) const {
  const double wall_ms = 1e-6 * static_cast<double>(now_ns() - call_started_ns_.load());
  if (!cpu_clock_ready_.load(std::memory_order_acquire)) {
    // Real hardware: the wall clock. A simulation whose CPU clock could not be had: only its
    // hang limit (the 1 s budget on the wall clock is what faulted CI's simulations).
    const double limit_ms =
        limits_.budget_on_thread_cpu ? limits_.hang_wall_ms : limits_.plugin_budget_ms;
    if (wall_ms <= limit_ms) return false;
    std::snprintf(detail->data(), detail->size(), "%s %s %.1f ms (budget %.1f ms)", call_name(call),
                  verb, wall_ms, limit_ms);
    return true;
  }
  const double cpu_ms = 1e-6 * static_cast<double>(cpu_now_ns() - call_started_cpu_ns_.load());
  if (cpu_ms > limits_.plugin_budget_ms) {
    std::snprintf(detail->data(), detail->size(), "%s %s %.1f ms of CPU (budget %.1f ms)",
                  call_name(call), verb, cpu_ms, limits_.plugin_budget_ms);
    return true;
  }
  if (wall_ms <= limits_.hang_wall_ms) return false;
  std::snprintf(detail->data(), detail->size(), "%s %s %.1f ms, blocked (hang limit %.0f ms)",
                call_name(call), verb, wall_ms, limits_.hang_wall_ms);
  return true;
}

bool ControlLoop::leave(Trip* trip) {
  // Out of the call first, so the watchdog never trips one that has returned in time; the
  // start times stay until the next enter().
  const int c = in_call_.exchange(0, std::memory_order_acq_rel);
  if (!overran(c, "took", &trip->detail)) return true;
  trip->what = "plugin call overran its budget";
  return false;
}

// A call that never returns cannot be caught by the control thread itself.
void ControlLoop::watchdog() {
  const double tightest_ms = limits_.budget_on_thread_cpu
                                 ? std::min(limits_.plugin_budget_ms, limits_.hang_wall_ms)
                                 : limits_.plugin_budget_ms;
  const auto poll = std::chrono::microseconds(
      std::clamp<int64_t>(static_cast<int64_t>(tightest_ms * 250), 1000, 20'000));
  std::array<char, 160> detail{};
  while (!watchdog_stop_.load(std::memory_order_acquire) && !ended()) {
    std::this_thread::sleep_for(poll);
    const int c = in_call_.load(std::memory_order_acquire);
    if (c == 0) continue;
    if (overran(c, "has not returned after", &detail) &&
        in_call_.load(std::memory_order_acquire) == c) {
      end(LoopState::kFault, "watchdog", detail.data());
      return;
    }
  }
}

void ControlLoop::run() {
  if (options_.realtime) {
    // Real-time scheduling when the system allows it (root or CAP_SYS_NICE; an rtprio limit):
    // the loop then preempts the HTTP threads instead of sharing the cores with them.
    sched_param sp{};
    sp.sched_priority = 80;
    realtime_priority_ = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  }
  const auto period = std::chrono::microseconds(
      static_cast<int64_t>(10'000 / std::clamp(options_.speed, 0.1, 100.0)));
  if (const CranioPerceptionApi* pc = perception_ ? perception_->perception() : nullptr;
      pc && pc->reset(perception_->get(), &err_) != CRANIO_OK)
    return end(LoopState::kFault, "perception reset failed", err_.message);

  cmd_.struct_size = sizeof cmd_;
  cmd_.active = 0;
  fb_.struct_size = sizeof fb_;
  fb_.wrench = wrench_.data();
  fb_.wrench_capacity = wrench_.size() / 6;
  fb_.audio = audio_.data();
  fb_.audio_capacity = audio_.size();
  auto next = clock_type::now();
  for (int k = 0; k < options_.max_cycles; ++k) {
    cycle_now_.store(static_cast<uint64_t>(k), std::memory_order_release);
    double lateness_ms = 0;
    if (options_.realtime) {
      next += period;
      std::this_thread::sleep_until(next);
      lateness_ms = std::chrono::duration<double, std::milli>(clock_type::now() - next).count();
      const size_t bin = std::min<size_t>(lateness_hist_.size() - 1,
                                          static_cast<size_t>(std::max(0.0, lateness_ms) * 100));
      ++lateness_hist_[bin];
      lateness_max_ms_ = std::max(lateness_max_ms_, lateness_ms);
    }
    if (!cycle(k, lateness_ms)) return;
  }
  end(LoopState::kFault, "cycle budget exhausted", nullptr);
}

bool ControlLoop::cycle(int k, double lateness_ms) {
  if (ended()) return false;  // the watchdog ended it
  if (estop_.load(std::memory_order_acquire) ||
      (options_.estop_latch && options_.estop_latch->load(std::memory_order_acquire))) {
    end(LoopState::kAborted, "emergency stop", nullptr);
    return false;
  }
  if (abort_.load(std::memory_order_acquire)) {
    end(LoopState::kAborted, abort_reason_.load(std::memory_order_relaxed), nullptr);
    return false;
  }
  const bool paused = pause_.load(std::memory_order_acquire);
  // Never overwrite an end the watchdog wrote meanwhile.
  LoopState was = state_.load(std::memory_order_acquire);
  if (was == LoopState::kRunning || was == LoopState::kPaused)
    state_.compare_exchange_strong(was, paused ? LoopState::kPaused : LoopState::kRunning);
  if (paused) cmd_.active = 0;  // hold where it is; the executor does not advance

  Trip trip;
  if (!sense(&trip)) {
    end(LoopState::kFault, trip.what, trip.detail.data());
    return false;
  }
  const double sent_progress = cmd_.active ? last_progress_ : 0;
  CranioPerceptionOutput po{};
  po.struct_size = sizeof po;
  po.state = CRANIO_STATE_AIR;
  CranioExecutorOutput eo{};
  eo.struct_size = sizeof eo;
  // The perception starts with T_main (at the bone surface), as in training: the approach
  // through air from wherever the tool was would shift its depth prior.
  const bool sensing = perception_ && last_phase_ != CRANIO_PHASE_IDLE;
  const bool rearmed = rearmed_;
  if (!paused) {
    rearmed_ = false;
    if (!perceive(sensing, &po, &trip) || !execute(perception_ ? &po : nullptr, &eo, &trip)) {
      end(LoopState::kFault, trip.what, trip.detail.data());
      return false;
    }
  }
  frame_.perception_progress = sent_progress;
  frame_.rearmed = rearmed && !paused;
  publish(k, paused, sensing, lateness_ms, po, eo);
  if (!paused && eo.phase == CRANIO_PHASE_DONE) {
    end(LoopState::kDone, nullptr, nullptr);
    return false;
  }
  return !ended();
}

bool ControlLoop::sense(Trip* trip) {
  fb_.wrench_count = fb_.audio_count = 0;
  enter(Call::kHardware);
  const CranioStatus st = hardware_.hardware()->cycle(hardware_.get(), &cmd_, &fb_, &err_);
  if (!leave(trip)) return false;
  if (ended()) return false;
  if (st != CRANIO_OK) {
    trip->what = "hardware cycle failed";
    std::snprintf(trip->detail.data(), trip->detail.size(), "%s", err_.message);
    return false;
  }
  if (!fb_.healthy) {
    trip->what = "hardware reports a fault";
    std::snprintf(trip->detail.data(), trip->detail.size(), "%s", err_.message);
    return false;
  }
  if (!monitors_.check_feedback(fb_, fb_.wrench_capacity, fb_.audio_capacity,
                                cycle_now_.load(std::memory_order_relaxed), trip))
    return false;
  return monitors_.check_samples(fb_, &samples_, trip);
}

bool ControlLoop::perceive(bool sensing, CranioPerceptionOutput* po, Trip* trip) {
  if (!sensing) return true;
  CranioSensorFrame f{};
  f.struct_size = sizeof f;
  f.time_s = fb_.time_s;
  f.wrench = fb_.wrench;
  f.wrench_count = fb_.wrench_count;
  if (options_.tool_twist_rad != 0) {
    // Bounded by this buffer, not by the feedback's capacity field (the plugin writes there).
    f.wrench_count = std::min<uint64_t>(fb_.wrench_count, untwisted_wrench_.size() / 6);
    robot::untwist_wrench(fb_.wrench, untwisted_wrench_.data(), f.wrench_count,
                          options_.tool_twist_rad);
    f.wrench = untwisted_wrench_.data();
  }
  f.wrench_rate_hz = fb_.wrench_rate_hz;
  f.audio = fb_.audio;
  f.audio_count = fb_.audio_count;
  f.audio_rate_hz = fb_.audio_rate_hz;
  f.progress = cmd_.active ? last_progress_ : 0;
  f.T_base_tcp = fb_.T_base_tcp;
  enter(Call::kPerception);
  const CranioStatus st = perception_->perception()->step(perception_->get(), &f, po, &err_);
  if (!leave(trip) || ended()) return false;
  if (st != CRANIO_OK) {
    trip->what = "perception failed";
    std::snprintf(trip->detail.data(), trip->detail.size(), "%s", err_.message);
    return false;
  }
  return monitors_.check_perception(*po, trip);
}

bool ControlLoop::rearm_perception(Trip* trip) {
  // A 1.0/1.1 perception has no rearm: its lock stays, and the executor takes it once its gate
  // opens (as before 1.2).
  const CranioPerceptionApi* pc = perception_ ? perception_->perception() : nullptr;
  if (!pc || pc->struct_size < offsetof(CranioPerceptionApi, rearm) + sizeof pc->rearm ||
      !pc->rearm)
    return true;
  enter(Call::kPerception);
  const CranioStatus st = pc->rearm(perception_->get(), &err_);
  if (!leave(trip) || ended()) return false;
  if (st != CRANIO_OK) {
    trip->what = "perception rearm failed";
    std::snprintf(trip->detail.data(), trip->detail.size(), "%s", err_.message);
    return false;
  }
  rearmed_ = true;
  return true;
}

bool ControlLoop::execute(const CranioPerceptionOutput* po, CranioExecutorOutput* eo, Trip* trip) {
  CranioExecutorInput in{};
  in.struct_size = sizeof in;
  in.time_s = fb_.time_s;
  in.dt_s = 0.01;
  in.T_base_tcp = fb_.T_base_tcp;
  in.perception = po;  // AIR until sensing starts
  in.force_n = samples_.force_mean_n;
  in.sound_rms = fb_.audio_count ? std::sqrt(samples_.sound_sq / double(fb_.audio_count)) : 0;
  in.sensed = fb_.wrench_count > 0 && fb_.audio_count > 0;
  if (fb_.audio_count >= 16 && fb_.audio_rate_hz > 0) {
    // The thin-plate ring on the spindle's resonance harmonic, and the harmonic below it.
    const auto tones =
        perception::ring_tones(fb_.audio, static_cast<size_t>(fb_.audio_count), fb_.audio_rate_hz,
                               options_.spindle_rpm, options_.ring_harmonic);
    in.ring_amplitude = tones.ring_amplitude;
    in.ring_reference_amplitude = tones.reference_amplitude;
    in.ring_sensed = 1;
  }
  enter(Call::kExecutor);
  const CranioStatus st = executor_.executor()->step(executor_.get(), &in, eo, &err_);
  if (!leave(trip) || ended()) return false;
  if (st != CRANIO_OK) {
    trip->what = "executor failed";
    std::snprintf(trip->detail.data(), trip->detail.size(), "%s", err_.message);
    return false;
  }
  if (!monitors_.check_command(*eo, fb_.T_base_tcp, in.dt_s, trip)) return false;
  if (eo->rearm_perception && po && !rearm_perception(trip)) return false;
  last_progress_ = eo->progress;
  last_phase_ = eo->phase;
  cmd_.active = 1;
  cmd_.T_base_tcp = eo->T_base_tcp_target;
  cmd_.feed_mm_s = eo->feed_mm_s;
  cmd_.spindle_rpm = eo->phase == CRANIO_PHASE_DONE || eo->phase == CRANIO_PHASE_RETRACT
                         ? 0
                         : options_.spindle_rpm;
  return true;
}

void ControlLoop::publish(int k, bool paused, bool sensing, double lateness_ms,
                          const CranioPerceptionOutput& po, const CranioExecutorOutput& eo) {
  // Filled in place: a frame is several kilobytes and this thread must not copy it twice.
  TelemetryFrame& t = frame_;
  t.cycle = static_cast<uint64_t>(k);
  t.time_s = fb_.time_s;
  t.paused = paused;
  for (int i = 0; i < 7; ++i) t.joints_rad[size_t(i)] = fb_.joint_position_rad[i];
  t.wrench_count = static_cast<uint32_t>(std::min<uint64_t>(fb_.wrench_count, t.kMaxWrench));
  t.audio_count = static_cast<uint32_t>(std::min<uint64_t>(fb_.audio_count, t.kMaxAudio));
  t.samples_truncated = fb_.wrench_count > t.kMaxWrench || fb_.audio_count > t.kMaxAudio;
  t.wrench_rate_hz = fb_.wrench_rate_hz;
  t.audio_rate_hz = fb_.audio_rate_hz;
  for (uint32_t i = 0; i < t.wrench_count; ++i)
    std::copy_n(fb_.wrench + 6 * i, 6, t.wrench[i].begin());
  std::copy_n(fb_.audio, t.audio_count, t.audio.begin());
  t.tcp = seven(fb_.T_base_tcp);
  t.target = seven(cmd_.T_base_tcp);
  t.feed_mm_s = cmd_.feed_mm_s;
  t.progress = eo.progress;
  t.force_n = samples_.force_max_n;
  t.sound_rms = fb_.audio_count ? std::sqrt(samples_.sound_sq / double(fb_.audio_count)) : 0;
  t.phase = eo.phase;
  t.state = sensing && !paused ? po.state : -1;
  t.locked = po.locked;
  t.breakthrough = eo.breakthrough;
  for (int i = 0; i < 5; ++i) {
    t.raw[size_t(i)] = po.raw_posterior[i];
    t.belief[size_t(i)] = po.belief[i];
  }
  for (int i = 0; i < 3; ++i) t.delta_mm[size_t(i)] = eo.delta_mm[i];
  t.pass = eo.pass;
  t.contact = eo.contact;
  t.sensed_free = eo.sensed_free;
  t.arc_offset_max_mm = eo.arc_offset_max_mm;
  t.refused_calls = eo.refused_calls;
  t.lateness_ms = lateness_ms;
  if (!ring_.push(t)) ++dropped_;
  ++cycles_;
}

}  // namespace cranio::session
