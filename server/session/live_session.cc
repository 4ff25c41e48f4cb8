#include "session/live_session.h"

#include <chrono>
#include <cmath>

#include "planning/plan_abi.h"
#include "util/clock.h"

namespace cranio::session {
namespace {

const char* phase_name(int phase) {
  switch (phase) {
    case CRANIO_PHASE_IDLE:
      return "approach";
    case CRANIO_PHASE_MAIN:
      return "main";
    case CRANIO_PHASE_RESIDUAL:
      return "residual";
    case CRANIO_PHASE_RETRACT:
      return "retract";
    case CRANIO_PHASE_DONE:
      return "done";
  }
  return "?";
}

const char* bone_state_name(int s) {
  static const char* kNames[] = {"air", "outer_cortical", "cancellous", "inner_cortical",
                                 "breakthrough"};
  return s >= 0 && s < 5 ? kNames[s] : "none";
}

json array7(const std::array<double, 7>& a) { return json(std::vector<double>(a.begin(), a.end())); }

// The session state a running loop is in, from the executor's phase.
std::string running_state(const TelemetryFrame& f) {
  if (f.paused) return "paused";
  if (f.phase == CRANIO_PHASE_RETRACT || f.phase == CRANIO_PHASE_DONE) return "retracting";
  if (f.phase == CRANIO_PHASE_RESIDUAL) return "residual";
  if (f.breakthrough) return "breakthrough";
  return "running";
}

}  // namespace

LiveSession::LiveSession(SessionSetup setup, SessionStore& store,
                         std::function<void(int64_t)> on_end)
    : setup_(std::move(setup)), store_(store), on_end_(std::move(on_end)) {}

LiveSession::~LiveSession() {
  if (loop_) loop_->abort();
  if (pump_thread_.joinable()) pump_thread_.join();
}

void LiveSession::arm() {
  hardware_ = std::make_unique<plugins::PluginInstance>(*setup_.hardware, setup_.hardware_config);
  if (setup_.perception)
    perception_ =
        std::make_unique<plugins::PluginInstance>(*setup_.perception, setup_.perception_config);
  executor_ = std::make_unique<plugins::PluginInstance>(*setup_.executor, "");
  CranioError err{};
  if (hardware_->hardware()->start(hardware_->get(), &err) != CRANIO_OK)
    throw std::runtime_error(setup_.hardware->name + " did not start: " + err.message);
  const auto main = planning::to_abi(setup_.main_path), aux = planning::to_abi(setup_.aux_path);
  const CranioTrajectory tm{main.data(), main.size()}, ta{aux.data(), aux.size()};
  double T[16];
  const Eigen::Matrix4d M = setup_.T_base_model.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T[4 * r + c] = M(r, c);
  const std::string params = setup_.executor_params.dump();
  if (executor_->executor()->load(executor_->get(), &tm, &ta, T, params.data(), params.size(),
                                  &err) != CRANIO_OK)
    throw std::runtime_error(setup_.executor->name + " refused the plan: " + err.message);
  set_state("armed");
}

void LiveSession::start() {
  if (loop_) throw std::logic_error("already started");
  loop_ = std::make_unique<ControlLoop>(*hardware_, perception_.get(), *executor_, setup_.limits,
                                        setup_.options);
  store_.set_started(setup_.id);
  set_state("running");
  emit(nullptr, "started", {{"realtime", setup_.options.realtime},
                            {"speed", setup_.options.speed}});
  loop_->start();
  pump_thread_ = std::thread([this] { pump(); });
}

void LiveSession::pause() {
  if (loop_) loop_->pause();
}
void LiveSession::resume() {
  if (loop_) loop_->resume();
}

void LiveSession::abort() {
  if (loop_) {
    loop_->abort();
    return;
  }
  // Armed, never started: stop the hardware and close the session here.
  CranioError err{};
  if (hardware_) hardware_->hardware()->safe_stop(hardware_->get(), &err);
  emit(nullptr, "aborted", {{"reason", "aborted by the operator before start"}});
  store_.finish(setup_.id, "aborted", "aborted by the operator before start", nullptr,
                json::object(), "");
  set_state("aborted");
  ended_ = true;
}

uint64_t LiveSession::estop() {
  if (loop_) return loop_->estop();
  CranioError err{};
  if (hardware_) hardware_->hardware()->safe_stop(hardware_->get(), &err);
  emit(nullptr, "estop", {});
  store_.finish(setup_.id, "aborted", "emergency stop", nullptr, json::object(), "");
  set_state("aborted", "emergency stop");
  ended_ = true;
  return 0;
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
  if (state != "done" && state != "aborted" && state != "fault") store_.set_state(setup_.id, state);
  broadcast(json{{"type", "state"}, {"state", state}, {"reason", reason}}.dump());
}

void LiveSession::subscribe(const std::shared_ptr<server::WebSocketSession>& ws,
                            double rate_hz) {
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
  e.id = store_.add_event(setup_.id, e);
  if (writer_) writer_->event({e.time_s, type, details});
  broadcast(json{{"type", "event"}, {"event", event_json(e)}}.dump());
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
          {"lateness_ms", f.lateness_ms},
          {"paused", f.paused}};
}

void LiveSession::handle(const TelemetryFrame& f) {
  ++frames_seen_;
  if (!f.paused) {
    // The recording holds exactly what the perception saw: paused cycles are left out.
    if (!writer_) {
      json meta = setup_.recording_metadata;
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
    writer_->cycle(c);
    if (f.samples_truncated && truncated_frames_++ == 0)
      emit(&f, "samples_truncated", {{"note", "more sensor samples per cycle than recorded"}});
  }
  if (f.paused != last_paused_) emit(&f, f.paused ? "paused" : "resumed", {});
  last_paused_ = f.paused;
  if (f.state != last_perception_state_ && f.state >= 0)
    emit(&f, "layer", {{"from", bone_state_name(last_perception_state_)},
                       {"to", bone_state_name(f.state)},
                       {"belief", std::vector<double>(f.belief.begin(), f.belief.end())}});
  last_perception_state_ = f.state;
  const bool latched_now = f.breakthrough && !last_breakthrough_;
  if (latched_now)
    emit(&f, "breakthrough_detected",
         {{"xi", f.progress},
          {"p_breakthrough_mm", {f.tcp[0], f.tcp[1], f.tcp[2]}},
          {"delta_mm", std::vector<double>(f.delta_mm.begin(), f.delta_mm.end())},
          {"delta_norm_mm",
           std::sqrt(f.delta_mm[0] * f.delta_mm[0] + f.delta_mm[1] * f.delta_mm[1] +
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
  // The breakthrough state shows for at least the cycle it was latched in.
  set_state(latched_now && !f.paused ? "breakthrough" : running_state(f));

  const auto bands = bands_.compute(f.audio.data(), f.audio_count, f.audio_rate_hz);
  std::vector<std::pair<std::shared_ptr<server::WebSocketSession>, uint64_t>> due;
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
      s.next_send = std::max(s.next_send + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(s.period_s)),
                             now - std::chrono::milliseconds(20));
      due.emplace_back(std::move(w), 0);
    }
    subscribers_.erase(std::remove_if(subscribers_.begin(), subscribers_.end(),
                                      [](const Subscriber& s) {
                                        auto w = s.ws.lock();
                                        return !w || !w->open();
                                      }),
                       subscribers_.end());
    if (due.empty()) return;
    j = frame_json(f);
  }
  j["type"] = "frame";
  auto text = std::make_shared<const std::string>(j.dump());
  for (auto& [w, unused] : due) w->send(text);
}

void LiveSession::pump() {
  TelemetryFrame f;
  for (;;) {
    const LoopState s = loop_->state();
    const bool finished = s == LoopState::kDone || s == LoopState::kAborted || s == LoopState::kFault;
    while (loop_->pop(&f)) {
      try {
        handle(f);
      } catch (const std::exception& e) {
        // Disk full or the like: the surgery goes on; the record says what was lost.
        if (writer_) writer_.reset();
        emit(&f, "recording_failed", {{"reason", e.what()}});
      }
    }
    // Tell slow clients how many frames they have lost (their queue dropped the oldest).
    {
      std::lock_guard lock(mutex_);
      for (auto& sub : subscribers_)
        if (auto w = sub.ws.lock()) {
          const uint64_t d = w->dropped_messages();
          if (d > sub.told_dropped && frames_seen_ >= sub.next_notice) {
            w->send(std::make_shared<const std::string>(
                json{{"type", "dropped"}, {"frames", d}}.dump()));
            sub.told_dropped = d;
            sub.next_notice = frames_seen_ + 50;
          }
        }
    }
    if (finished) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  finish();
}

void LiveSession::finish() {
  loop_->join();
  const LoopState s = loop_->state();
  const std::string reason = loop_->reason();
  const std::string final_state = s == LoopState::kDone ? "done" : s == LoopState::kFault ? "fault"
                                                                                          : "aborted";
  TelemetryFrame last{};
  {
    std::lock_guard lock(mutex_);
    if (last_frame_) last = *last_frame_;
  }
  last.cycle = loop_->stopped_at_cycle();
  if (s == LoopState::kFault)
    emit(&last, "trip", {{"reason", reason}});
  else if (s == LoopState::kAborted)
    emit(&last, reason == "emergency stop" ? "estop" : "aborted", {{"reason", reason}});
  else
    emit(&last, "done", {});
  json truth = nullptr;
  CranioBuffer b{nullptr, 0};
  CranioError err{};
  if (hardware_->hardware()->truth &&
      hardware_->hardware()->truth(hardware_->get(), &b, &err) == CRANIO_OK) {
    truth = json::parse(hardware_->take(b), nullptr, false);
    if (truth.is_discarded()) truth = nullptr;
  }
  const LoopStats st = loop_->stats();
  const json stats = {{"cycles", st.cycles},
                      {"dropped_frames", st.dropped_frames},
                      {"lateness_p99_ms", st.lateness_p99_ms},
                      {"lateness_max_ms", st.lateness_max_ms},
                      {"realtime_priority", st.realtime_priority},
                      {"stopped_at_cycle", loop_->stopped_at_cycle()},
                      {"truncated_frames", truncated_frames_}};
  std::string file;
  if (writer_) {
    try {
      if (!truth.is_null()) writer_->event({last.time_s, "truth", truth});
      writer_->finish();
      file = setup_.recording_file.string();
    } catch (const std::exception& e) {
      emit(&last, "recording_failed", {{"reason", e.what()}});
    }
    writer_.reset();
  }
  store_.finish(setup_.id, final_state, reason, truth, stats, file);
  set_state(final_state, reason);
  broadcast(json{{"type", "end"}, {"session", store_.get(setup_.id).value_or(json())}}.dump());
  {
    std::lock_guard lock(mutex_);
    for (auto& sub : subscribers_)
      if (auto w = sub.ws.lock()) w->close(server::websocket::close_code::normal);
    subscribers_.clear();
  }
  // Release the devices: the hardware instance's destructor closes the connection.
  executor_.reset();
  perception_.reset();
  hardware_.reset();
  ended_ = true;
  if (on_end_) on_end_(setup_.id);
}

}  // namespace cranio::session
