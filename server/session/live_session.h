// One armed or running session: its plugin instances, its control loop, and the telemetry
// pump — a thread of its own that drains the loop's ring, writes the recording, turns phase
// and state changes into events (stored and broadcast), and feeds WebSocket subscribers at the
// rate each asked for. The pump may block on disk and locks; the control loop never waits on it.
//
// Threads: the REST side calls arm/start/pause/resume/abort (serialised by a lifecycle mutex);
// estop() takes no lock at all and may come from any thread at any moment — before start, while
// the hardware is still starting, mid-cut. It latches first; the control loop checks the latch
// every cycle, so an e-stop can never be lost between "not started yet" and "running".
#pragma once

#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "http/websocket_session.h"
#include "plugin_host/plugin_host.h"
#include "recording/recording.h"
#include "session/control_loop.h"
#include "session/navigation_feed.h"
#include "session/session_setup.h"
#include "session/session_store.h"
#include "session/sound_bands.h"

namespace cranio::session {

class LiveSession {
 public:
  // `hardware` is the instance the manager created, described and gave the cell context.
  // `navigation` (may be null) is told the plan, the tool pose, the states and the events.
  LiveSession(SessionSetup setup, std::unique_ptr<plugins::PluginInstance> hardware,
              SessionStore& store, std::shared_ptr<NavigationFeed> navigation = nullptr);
  ~LiveSession();
  LiveSession(const LiveSession&) = delete;
  LiveSession& operator=(const LiveSession&) = delete;

  // Starts the hardware (a real robot may take seconds; an e-stop meanwhile safe-stops it),
  // instantiates perception and executor, loads the trajectories and sets the depth floor from
  // the executor's limits. Throws std::runtime_error with the plugin's message.
  void arm();
  // Throws std::logic_error when already started or ended, or when e-stopped (then the session
  // is closed as e-stopped first).
  void start();
  void pause();
  void resume();
  // Ends the session: a running loop stops at its next cycle; an unstarted one is closed now.
  // `reason` must be a string literal (the control thread reads it later).
  void abort(const char* reason = "aborted by the operator");
  // Lock-free, any thread: latches the e-stop and safe-stops the hardware. Returns the control
  // cycle in flight (0 before start).
  uint64_t estop();
  bool estop_latched() const { return estop_latch_.load(std::memory_order_acquire); }
  // Lock-free, any thread (SIGTERM): a running loop ends at its next cycle with `reason` (a
  // string literal) and the hardware is safe-stopped now; an unstarted session is left to
  // abort().
  void stop_now(const char* reason);
  // Closes an e-stopped session that never started (its record, its devices). Idempotent.
  void settle();

  int64_t id() const { return setup_.id; }
  const SessionSetup& setup() const { return setup_; }
  std::string state() const;
  bool started() const { return started_.load(std::memory_order_acquire); }
  bool ended() const { return ended_.load(std::memory_order_acquire); }
  // A subscriber gets a snapshot now, then at most rate_hz frames per second of wall time
  // (a hurried simulation is thinned, not queued), every event, and an end message.
  void subscribe(const std::shared_ptr<server::WebSocketSession>& ws, double rate_hz);
  void set_rate(const server::WebSocketSession* ws, double rate_hz);
  size_t subscriber_count() const;

 private:
  struct Subscriber {
    std::weak_ptr<server::WebSocketSession> ws;
    double period_s = 0.05;
    std::chrono::steady_clock::time_point next_send{};
    uint64_t told_dropped = 0, next_notice = 0;  // "you lost frames" at most twice a second
  };
  void pump();
  void handle(const TelemetryFrame& f);
  void record(const TelemetryFrame& f);
  void send_frame(const TelemetryFrame& f);
  void notify_dropped();
  // Stores (and records, and broadcasts) an event; a failing database loses the event, never
  // the session.
  void emit(const TelemetryFrame* f, const std::string& type, const json& details);
  void set_state(const std::string& state, const std::string& reason = "");
  // A navigation feed that fails (out of memory) loses its message, never the session.
  template <typename Call>
  void tell_navigation(Call call) noexcept;
  void broadcast(const std::string& text);  // never dropped by a slow client
  void finish();
  void emit_end(const TelemetryFrame& last, LoopState s, const std::string& reason, bool exited);
  json hardware_truth();
  std::string close_recording(const TelemetryFrame& last, const json& truth);
  void say_goodbye();
  void close_unstarted(const std::string& state, const std::string& event,
                       const std::string& reason);
  void release_devices();
  json frame_json(const TelemetryFrame& f) const;  // with last_bands_ (mutex_ held)

  SessionSetup setup_;
  SessionStore& store_;
  std::shared_ptr<NavigationFeed> navigation_;
  std::unique_ptr<plugins::PluginInstance> hardware_, perception_, executor_;
  std::unique_ptr<ControlLoop> loop_;
  std::thread pump_thread_;
  std::atomic<bool> estop_latch_{false}, started_{false}, ended_{false};
  // The e-stop's lock-free view of the devices: cleared (and waited for) before they go.
  std::atomic<plugins::PluginInstance*> hardware_for_estop_{nullptr};
  std::atomic<ControlLoop*> loop_for_estop_{nullptr};
  std::atomic<int> estops_in_flight_{0};
  std::mutex lifecycle_mutex_;  // arm, start, abort, settle — never estop

  mutable std::mutex mutex_;  // state_, last_frame_, subscribers_
  std::string state_ = "created";
  std::optional<TelemetryFrame> last_frame_;
  std::array<double, SoundBands::kBands> last_bands_{};
  std::vector<Subscriber> subscribers_;

  // Pump-thread only.
  std::unique_ptr<recording::Writer> writer_;
  bool recording_failed_ = false;  // never reopened: a reopen would truncate what was written
  int last_phase_ = -1, last_perception_state_ = -1, last_pass_ = 0;
  bool last_sensed_free_ = false;
  int32_t last_refused_calls_ = 0;
  uint64_t recorded_cycles_ = 0;
  bool last_breakthrough_ = false, last_paused_ = false;
  std::optional<uint64_t> last_cycle_;
  uint64_t frames_seen_ = 0, truncated_frames_ = 0, gap_frames_ = 0;
  std::vector<uint8_t> no_labels_;
  SoundBands bands_;
};

}  // namespace cranio::session
