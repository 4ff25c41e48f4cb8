#include "session/live_session.h"

#include <chrono>
#include <cmath>

#include "execution/vocabulary.h"
#include "log.h"
#include "planning/plan_abi.h"
#include "util/clock.h"

namespace cranio::session {
namespace {

json array7(const std::array<double, 7>& a) {
  return json(std::vector<double>(a.begin(), a.end()));
}

// The session state a running loop is in, from the executor's phase.
std::string running_state(const TelemetryFrame& f) {
  if (f.paused) return "paused";
  if (f.phase == CRANIO_PHASE_RETRACT || f.phase == CRANIO_PHASE_DONE) return "retracting";
  if (f.phase == CRANIO_PHASE_RESIDUAL) return "residual";
  if (f.breakthrough) return "breakthrough";
  return "running";
}

// Whether a plugin's table (built against an older minor version) has `member`.
template <typename Api, typename Fn>
bool provides(const Api* api, Fn Api::*member) {
  if (!api || !(api->*member)) return false;
  const auto offset =
      reinterpret_cast<const char*>(&(api->*member)) - reinterpret_cast<const char*>(api);
  return api->struct_size >= static_cast<uint32_t>(offset) + sizeof(Fn);
}

// How long a stuck control thread is waited for before it is abandoned.
constexpr auto kExitWait = std::chrono::seconds(3);

}  // namespace

LiveSession::LiveSession(SessionSetup setup, std::unique_ptr<plugins::PluginInstance> hardware,
                         SessionStore& store, std::shared_ptr<NavigationFeed> navigation)
    : setup_(std::move(setup)),
      store_(store),
      navigation_(std::move(navigation)),
      hardware_(std::move(hardware)) {
  if (!hardware_ || !hardware_->hardware())
    throw std::invalid_argument("a session needs a hardware instance");
  hardware_for_estop_.store(hardware_.get(), std::memory_order_release);
}

template <typename Call>
void LiveSession::tell_navigation(Call call) noexcept {
  if (!navigation_) return;
  try {
    call(*navigation_);
  } catch (const std::exception& e) {
    log::error("session.navigation_failed", {{"session_id", setup_.id}, {"reason", e.what()}});
  }
}

LiveSession::~LiveSession() {
  if (loop_) loop_->abort();
  if (pump_thread_.joinable()) pump_thread_.join();
  release_devices();
}

void LiveSession::arm() {
  std::lock_guard lock(lifecycle_mutex_);
  if (estop_latched()) throw std::runtime_error("emergency stop before the hardware started");
  CranioError err{};
  if (hardware_->hardware()->start(hardware_->get(), &err) != CRANIO_OK)
    throw std::runtime_error(setup_.hardware->name + " did not start: " + err.message);
  // An e-stop while a real robot was starting safe-stopped it already; do not go on.
  if (estop_latched()) throw std::runtime_error("emergency stop while the hardware was starting");
  if (setup_.perception)
    perception_ =
        std::make_unique<plugins::PluginInstance>(*setup_.perception, setup_.perception_config);
  executor_ = std::make_unique<plugins::PluginInstance>(*setup_.executor, "");
  const auto main = planning::to_abi(setup_.main_path), aux = planning::to_abi(setup_.aux_path);
  const CranioTrajectory tm{main.data(), main.size()}, ta{aux.data(), aux.size()};
  double T[16];
  const Eigen::Matrix4d M = setup_.T_base_model.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T[4 * r + c] = M(r, c);
  const std::string params = setup_.executor_params.dump();
  const CranioExecutorApi* ex = executor_->executor();
  if (ex->load(executor_->get(), &tm, &ta, T, params.data(), params.size(), &err) != CRANIO_OK)
    throw std::runtime_error(setup_.executor->name + " refused the plan: " + err.message);
  // The depth guard needs to know how deep the executor may search; a 1.0 executor that
  // cannot say gets none below T_aux.
  double below_aux_mm = 0;
  if (provides(ex, &CranioExecutorApi::limits)) {
    CranioExecutorLimits l{};
    l.struct_size = sizeof l;
    if (ex->limits(executor_->get(), &l, &err) != CRANIO_OK)
      throw std::runtime_error(setup_.executor->name +
                               " did not report its limits: " + err.message);
    if (!(l.max_depth_below_aux_mm >= 0 && l.max_depth_below_aux_mm <= 10))
      throw std::runtime_error(setup_.executor->name + " reports an implausible search depth");
    below_aux_mm = l.max_depth_below_aux_mm;
  }
  set_depth_floor(&setup_, below_aux_mm, setup_.depth_margin_mm);
  tell_navigation([&](NavigationFeed& n) {
    n.plan(setup_.id, setup_.main_path, setup_.aux_path, setup_.T_base_model);
  });
  set_state("armed");
}

void LiveSession::start() {
  std::lock_guard lock(lifecycle_mutex_);
  if (ended()) throw std::logic_error("it has ended");
  if (started()) throw std::logic_error("already started");
  if (estop_latched()) {
    close_unstarted("aborted", "estop", "emergency stop");
    throw std::logic_error("it was e-stopped before it started");
  }
  // The records first: a database that fails here leaves an armed session, not a loop that
  // runs without a record.
  store_.set_started(setup_.id);
  set_state("running");
  emit(nullptr, "started",
       {{"realtime", setup_.options.realtime}, {"speed", setup_.options.speed}});
  setup_.options.estop_latch = &estop_latch_;
  loop_ = std::make_unique<ControlLoop>(*hardware_, perception_.get(), *executor_, setup_.limits,
                                        setup_.options);
  loop_for_estop_.store(loop_.get(), std::memory_order_release);
  started_.store(true, std::memory_order_release);
  loop_->start();
  pump_thread_ = std::thread([this] { pump(); });
}

void LiveSession::pause() {
  if (started()) loop_->pause();
}
void LiveSession::resume() {
  if (started()) loop_->resume();
}

void LiveSession::abort(const char* reason) {
  std::lock_guard lock(lifecycle_mutex_);
  if (ended()) return;
  if (started()) {
    loop_->abort(reason);
    return;
  }
  CranioError err{};
  hardware_->hardware()->safe_stop(hardware_->get(), &err);
  close_unstarted("aborted", "aborted", std::string(reason) + " before start");
}

uint64_t LiveSession::estop() {
  estops_in_flight_.fetch_add(1, std::memory_order_acq_rel);
  estop_latch_.store(true, std::memory_order_release);
  uint64_t cycle = 0;
  if (ControlLoop* loop = loop_for_estop_.load(std::memory_order_acquire)) cycle = loop->estop();
  // Also from this thread: the control thread may be inside a plugin call, or not running.
  if (plugins::PluginInstance* hw = hardware_for_estop_.load(std::memory_order_acquire)) {
    CranioError err{};
    hw->hardware()->safe_stop(hw->get(), &err);
  }
  estops_in_flight_.fetch_sub(1, std::memory_order_acq_rel);
  return cycle;
}

void LiveSession::stop_now(const char* reason) {
  estops_in_flight_.fetch_add(1, std::memory_order_acq_rel);
  if (ControlLoop* loop = loop_for_estop_.load(std::memory_order_acquire)) loop->abort(reason);
  if (plugins::PluginInstance* hw = hardware_for_estop_.load(std::memory_order_acquire)) {
    CranioError err{};
    hw->hardware()->safe_stop(hw->get(), &err);
  }
  estops_in_flight_.fetch_sub(1, std::memory_order_acq_rel);
}

void LiveSession::settle() {
  std::lock_guard lock(lifecycle_mutex_);
  if (ended() || started() || !estop_latched()) return;
  close_unstarted("aborted", "estop", "emergency stop");
}

void LiveSession::close_unstarted(const std::string& state, const std::string& event,
                                  const std::string& reason) {
  emit(nullptr, event, {{"reason", reason}});
  try {
    store_.finish(setup_.id, state, reason, nullptr, json::object(), "");
  } catch (const std::exception& e) {
    log::error("session.store_failed", {{"session_id", setup_.id}, {"reason", e.what()}});
  }
  set_state(state, reason);
  tell_navigation([&](NavigationFeed& n) { n.ended(setup_.id); });
  release_devices();
  ended_.store(true, std::memory_order_release);
}

void LiveSession::release_devices() {
  hardware_for_estop_.store(nullptr, std::memory_order_release);
  while (estops_in_flight_.load(std::memory_order_acquire) > 0) std::this_thread::yield();
  executor_.reset();
  perception_.reset();
  if (hardware_) {
    CranioError err{};
    hardware_->hardware()->stop(hardware_->get(), &err);
    hardware_.reset();  // its destructor closes the connection
  }
}

std::string LiveSession::state() const {
  std::lock_guard lock(mutex_);
  return state_;
}

void LiveSession::set_state(const std::string& state, const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (state_ == state) return;
    state_ = state;
  }
  if (state != "done" && state != "aborted" && state != "fault") {
    try {
      store_.set_state(setup_.id, state);
    } catch (const std::exception& e) {
      log::error("session.store_failed", {{"session_id", setup_.id}, {"reason", e.what()}});
    }
  }
  broadcast(json{{"type", "state"}, {"state", state}, {"reason", reason}}.dump());
  tell_navigation([&](NavigationFeed& n) { n.state(setup_.id, state, reason); });
}

void LiveSession::subscribe(const std::shared_ptr<server::WebSocketSession>& ws, double rate_hz) {
  json snapshot = {{"type", "snapshot"}, {"session", store_.get(setup_.id).value_or(json())}};
  json events = json::array();
  for (const auto& e : store_.events(setup_.id)) events.push_back(event_json(e));
  snapshot["events"] = events;
  std::lock_guard lock(mutex_);
  snapshot["session"]["state"] = state_;
  snapshot["frame"] = last_frame_ ? frame_json(*last_frame_) : json(nullptr);
  ws->send(std::make_shared<const std::string>(snapshot.dump()), false);
  subscribers_.push_back({ws, 1.0 / std::clamp(rate_hz, 0.1, 100.0), {}, 0, 0});
}

void LiveSession::set_rate(const server::WebSocketSession* ws, double rate_hz) {
  std::lock_guard lock(mutex_);
  for (auto& s : subscribers_)
    if (s.ws.lock().get() == ws) s.period_s = 1.0 / std::clamp(rate_hz, 0.1, 100.0);
}

size_t LiveSession::subscriber_count() const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  for (const auto& s : subscribers_)
    if (auto w = s.ws.lock(); w && w->open()) ++n;
  return n;
}

void LiveSession::broadcast(const std::string& text) {
  auto shared = std::make_shared<const std::string>(text);
  std::lock_guard lock(mutex_);
  for (auto& s : subscribers_)
    if (auto w = s.ws.lock()) w->send(shared, false);
}

void LiveSession::emit(const TelemetryFrame* f, const std::string& type, const json& details) {
  SessionEvent e;
  e.time_s = f ? f->time_s : 0;
  e.cycle = f ? static_cast<int64_t>(f->cycle) : 0;
  e.type = type;
  e.details = details;
  e.at = utc_now_iso8601();
  try {
    e.id = store_.add_event(setup_.id, e);
  } catch (const std::exception& ex) {
    log::error("session.event_lost",
               {{"session_id", setup_.id}, {"type", type}, {"reason", ex.what()}});
  }
  if (writer_ && !recording_failed_) {
    try {
      writer_->event({e.time_s, type, details});
    } catch (const std::exception& ex) {
      recording_failed_ = true;
      log::error("session.recording_failed", {{"session_id", setup_.id}, {"reason", ex.what()}});
    }
  }
  broadcast(json{{"type", "event"}, {"event", event_json(e)}}.dump());
  tell_navigation([&](NavigationFeed& n) { n.event(setup_.id, type, details); });
}

json LiveSession::frame_json(const TelemetryFrame& f) const {
  return {{"cycle", f.cycle},
          {"time_s", f.time_s},
          {"tcp", array7(f.tcp)},
          {"target", array7(f.target)},
          {"joints_rad", array7(f.joints_rad)},
          {"xi", f.progress},
          {"feed_mm_s", f.feed_mm_s},
          {"force_n", f.force_n},
          {"sound_rms", f.sound_rms},
          {"sound_db", f.sound_rms > 0 ? 20 * std::log10(f.sound_rms) : -120.0},
          {"sound_bands_db", std::vector<double>(last_bands_.begin(), last_bands_.end())},
          {"phase", phase_name(f.phase)},
          {"state", bone_state_name(f.state)},
          {"raw", std::vector<double>(f.raw.begin(), f.raw.end())},
          {"belief", std::vector<double>(f.belief.begin(), f.belief.end())},
          {"locked", f.locked != 0},
          {"breakthrough", f.breakthrough != 0},
          {"delta_mm", std::vector<double>(f.delta_mm.begin(), f.delta_mm.end())},
          {"pass", f.pass},
          {"contact", f.contact != 0},
          {"sensed_free", f.sensed_free != 0},
          {"arc_offset_max_mm", f.arc_offset_max_mm},
          {"refused_calls", f.refused_calls},
          {"lateness_ms", f.lateness_ms},
          {"paused", f.paused}};
}

// The recording holds exactly what the perception saw: paused cycles are left out. Once a
// write fails (disk full) the recording stops there and is never reopened: a reopen would
// truncate the part already on disk.
void LiveSession::record(const TelemetryFrame& f) {
  if (recording_failed_ || f.paused) return;
  try {
    if (!writer_) {
      json meta = setup_.recording_metadata;
      meta["session_id"] = setup_.id;
      meta["force_rate_hz"] = f.wrench_rate_hz;
      meta["audio_rate_hz"] = f.audio_rate_hz;
      meta["labels"] = "none";
      meta["state_lag_cycles"] = 0;  // a cycle's perception state is stored with that cycle
      std::filesystem::create_directories(setup_.recording_file.parent_path());
      writer_ = std::make_unique<recording::Writer>(setup_.recording_file, meta);
    }
    no_labels_.assign(f.wrench_count, 0);
    writer_->wrench(f.wrench.data(), f.wrench_count, no_labels_.data());
    writer_->audio(f.audio.data(), f.audio_count);
    recording::CycleRecord c;
    c.time_s = f.time_s;
    c.tcp_measured = f.tcp;
    c.tcp_commanded = f.target;
    c.feed_mm_s = f.feed_mm_s;
    c.progress = f.perception_progress;
    c.joints_rad = f.joints_rad;
    c.phase = f.phase;
    c.state = f.state;
    // The recording only (not the event store: it may be every cycle of a refused call): a
    // replay re-arms its filter where the live one was.
    if (f.rearmed) writer_->event({f.time_s, "perception_rearmed", {{"cycle", recorded_cycles_}}});
    writer_->cycle(c);
    ++recorded_cycles_;
  } catch (const std::exception& e) {
    recording_failed_ = true;
    emit(&f, "recording_failed", {{"reason", e.what()}, {"at_cycle", f.cycle}});
  }
}

void LiveSession::handle(const TelemetryFrame& f) {
  ++frames_seen_;
  tell_navigation([&](NavigationFeed& n) { n.tool(setup_.id, f.tcp); });
  // A full ring dropped frames: say where, in the events and in the recording.
  if (last_cycle_ && f.cycle != *last_cycle_ + 1) {
    const uint64_t lost = f.cycle - *last_cycle_ - 1;
    gap_frames_ += lost;
    emit(&f, "frames_dropped",
         {{"from_cycle", *last_cycle_ + 1}, {"to_cycle", f.cycle - 1}, {"frames", lost}});
  }
  last_cycle_ = f.cycle;
  record(f);
  if (f.samples_truncated && truncated_frames_++ == 0)
    emit(&f, "samples_truncated", {{"note", "more sensor samples per cycle than recorded"}});
  if (f.paused != last_paused_) emit(&f, f.paused ? "paused" : "resumed", {});
  last_paused_ = f.paused;
  if (f.state != last_perception_state_ && f.state >= 0)
    emit(&f, "layer",
         {{"from", bone_state_name(last_perception_state_)},
          {"to", bone_state_name(f.state)},
          {"belief", std::vector<double>(f.belief.begin(), f.belief.end())}});
  last_perception_state_ = f.state;
  const bool latched_now = f.breakthrough && !last_breakthrough_;
  if (latched_now)
    emit(
        &f, "breakthrough_detected",
        {{"xi", f.progress},
         {"p_breakthrough_mm", {f.tcp[0], f.tcp[1], f.tcp[2]}},
         {"delta_mm", std::vector<double>(f.delta_mm.begin(), f.delta_mm.end())},
         {"delta_norm_mm", std::sqrt(f.delta_mm[0] * f.delta_mm[0] + f.delta_mm[1] * f.delta_mm[1] +
                                     f.delta_mm[2] * f.delta_mm[2])}});
  last_breakthrough_ = f.breakthrough;
  // T_mod starts where the residual pass begins after a breakthrough, or at the breakthrough
  // itself when it came during T_aux.
  const json target = {f.target[0], f.target[1], f.target[2]};
  if (f.phase != last_phase_) {
    if (f.phase == CRANIO_PHASE_RESIDUAL)
      emit(&f, f.breakthrough ? "t_mod_started" : "t_aux_started", {{"target_mm", target}});
    else
      emit(&f, "phase", {{"phase", phase_name(f.phase)}});
  } else if (latched_now && f.phase == CRANIO_PHASE_RESIDUAL) {
    emit(&f, "t_mod_started", {{"target_mm", target}});
  }
  last_phase_ = f.phase;
  if (f.pass != last_pass_ && f.pass > 0)
    emit(&f, "completion_pass", {{"pass", f.pass}, {"arc_offset_max_mm", f.arc_offset_max_mm}});
  last_pass_ = f.pass;
  if (f.sensed_free && !last_sensed_free_)
    emit(&f, "flap_free_sensed", {{"pass", f.pass}, {"arc_offset_max_mm", f.arc_offset_max_mm}});
  last_sensed_free_ = f.sensed_free;
  // A paused frame carries no executor output (its counts read 0).
  if (!f.paused) {
    if (f.refused_calls > last_refused_calls_)
      emit(&f, "breakthrough_refused", {{"xi", f.progress}, {"refused_calls", f.refused_calls}});
    last_refused_calls_ = f.refused_calls;
  }
  // The breakthrough state shows for at least the cycle it was latched in.
  set_state(latched_now && !f.paused ? "breakthrough" : running_state(f));
  send_frame(f);
}

void LiveSession::send_frame(const TelemetryFrame& f) {
  const auto bands = bands_.compute(f.audio.data(), f.audio_count, f.audio_rate_hz);
  std::vector<std::shared_ptr<server::WebSocketSession>> due;
  json j;
  {
    std::lock_guard lock(mutex_);
    last_frame_ = f;
    last_bands_ = bands;
    const auto now = std::chrono::steady_clock::now();
    for (auto& s : subscribers_) {
      auto w = s.ws.lock();
      if (!w || !w->open() || now < s.next_send) continue;
      // Paced on the wall clock; a late pump does not make up for lost time with a burst.
      s.next_send =
          std::max(s.next_send + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(s.period_s)),
                   now - std::chrono::milliseconds(20));
      due.push_back(std::move(w));
    }
    std::erase_if(subscribers_, [](const Subscriber& s) {
      auto w = s.ws.lock();
      return !w || !w->open();
    });
    if (due.empty()) return;
    j = frame_json(f);
  }
  j["type"] = "frame";
  auto text = std::make_shared<const std::string>(j.dump());
  for (auto& w : due) w->send(text);
}

// Tells slow clients how many frames they have lost (their queue dropped the oldest).
void LiveSession::notify_dropped() {
  std::lock_guard lock(mutex_);
  for (auto& sub : subscribers_)
    if (auto w = sub.ws.lock()) {
      const uint64_t d = w->dropped_messages();
      if (d > sub.told_dropped && frames_seen_ >= sub.next_notice) {
        w->send(
            std::make_shared<const std::string>(json{{"type", "dropped"}, {"frames", d}}.dump()));
        sub.told_dropped = d;
        sub.next_notice = frames_seen_ + 50;
      }
    }
}

void LiveSession::pump() {
  TelemetryFrame f;
  for (;;) {
    const LoopState s = loop_->state();
    const bool finished =
        s == LoopState::kDone || s == LoopState::kAborted || s == LoopState::kFault;
    while (loop_->pop(&f)) {
      try {
        handle(f);
      } catch (const std::exception& e) {
        // The surgery goes on; the log says what this frame lost.
        log::error("session.frame_lost", {{"session_id", setup_.id}, {"reason", e.what()}});
      }
    }
    try {
      notify_dropped();
    } catch (const std::exception&) {
    }
    if (finished) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  try {
    finish();
  } catch (const std::exception& e) {
    log::error("session.finish_failed", {{"session_id", setup_.id}, {"reason", e.what()}});
    ended_.store(true, std::memory_order_release);
  }
}

void LiveSession::finish() {
  // A control thread stuck in a plugin call (the watchdog tripped) is let go; its instances are
  // then never destroyed (it may still touch them).
  const bool exited = loop_->wait_exit(kExitWait);
  if (exited)
    loop_->join();
  else
    loop_->abandon();
  const LoopState s = loop_->state();
  const std::string reason = loop_->reason();
  const std::string final_state = s == LoopState::kDone    ? "done"
                                  : s == LoopState::kFault ? "fault"
                                                           : "aborted";
  TelemetryFrame last{};
  {
    std::lock_guard lock(mutex_);
    if (last_frame_) last = *last_frame_;
  }
  last.cycle = loop_->stopped_at_cycle();
  emit_end(last, s, reason, exited);
  const json truth = exited ? hardware_truth() : json(nullptr);
  const LoopStats st = exited ? loop_->stats() : LoopStats{};
  const json stats = {{"cycles", st.cycles},
                      {"dropped_frames", st.dropped_frames},
                      {"lateness_p99_ms", st.lateness_p99_ms},
                      {"lateness_max_ms", st.lateness_max_ms},
                      {"realtime_priority", st.realtime_priority},
                      {"stopped_at_cycle", loop_->stopped_at_cycle()},
                      {"truncated_frames", truncated_frames_},
                      {"gap_frames", gap_frames_},
                      {"recording_complete", writer_ && !recording_failed_}};
  const std::string file = close_recording(last, truth);
  try {
    store_.finish(setup_.id, final_state, reason, truth, stats, file);
  } catch (const std::exception& e) {
    // The row stays live; the next start-up closes it as a fault to be acknowledged.
    log::error("session.store_failed", {{"session_id", setup_.id}, {"reason", e.what()}});
  }
  set_state(final_state, reason);
  tell_navigation([&](NavigationFeed& n) { n.ended(setup_.id); });
  say_goodbye();
  if (exited) {
    release_devices();
  } else {
    hardware_for_estop_.store(nullptr, std::memory_order_release);
    while (estops_in_flight_.load(std::memory_order_acquire) > 0) std::this_thread::yield();
    (void)hardware_.release();
    (void)perception_.release();
    (void)executor_.release();
    (void)loop_.release();
  }
  ended_.store(true, std::memory_order_release);
}

void LiveSession::emit_end(const TelemetryFrame& last, LoopState s, const std::string& reason,
                           bool exited) {
  if (s == LoopState::kFault)
    emit(&last, "trip", {{"reason", reason}});
  else if (s == LoopState::kAborted)
    emit(&last, reason == "emergency stop" ? "estop" : "aborted", {{"reason", reason}});
  else
    emit(&last, "done", {});
  if (!exited)
    emit(&last, "control_thread_stuck",
         {{"note", "a plugin call never returned; its instances stay loaded: restart craniod"}});
}

json LiveSession::hardware_truth() {
  if (!hardware_->hardware()->truth) return nullptr;
  CranioBuffer b{nullptr, 0};
  CranioError err{};
  if (hardware_->hardware()->truth(hardware_->get(), &b, &err) != CRANIO_OK) return nullptr;
  json truth = json::parse(hardware_->take(b), nullptr, false);
  return truth.is_discarded() ? json(nullptr) : truth;
}

// Ends the recording (with the truth as its last event); the file, or "" if it is incomplete.
std::string LiveSession::close_recording(const TelemetryFrame& last, const json& truth) {
  if (!writer_) return "";
  std::string file;
  try {
    if (!truth.is_null() && !recording_failed_) writer_->event({last.time_s, "truth", truth});
    if (!recording_failed_) writer_->finish();
    file = setup_.recording_file.string();
  } catch (const std::exception& e) {
    recording_failed_ = true;
    emit(&last, "recording_failed", {{"reason", e.what()}});
  }
  writer_.reset();
  return recording_failed_ ? "" : file;
}

// The end message to every subscriber, then a normal close.
void LiveSession::say_goodbye() {
  json end = {{"type", "end"}, {"session", nullptr}};
  try {
    end["session"] = store_.get(setup_.id).value_or(json());
  } catch (const std::exception&) {
  }
  broadcast(end.dump());
  std::lock_guard lock(mutex_);
  for (auto& sub : subscribers_)
    if (auto w = sub.ws.lock()) w->close(server::websocket::close_code::normal);
  subscribers_.clear();
}

}  // namespace cranio::session
