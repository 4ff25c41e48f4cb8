// One armed or running session: its plugin instances, its control loop, and the telemetry
// pump — a thread of its own that drains the loop's ring, writes the recording, turns phase
// and state changes into events (stored and broadcast), and feeds WebSocket subscribers at the
// rate each asked for. The pump may block on disk and locks; the control loop never waits on it.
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
#include "planning/plan_types.h"
#include "plugin_host/plugin_host.h"
#include "recording/recording.h"
#include "session/control_loop.h"
#include "session/session_store.h"
#include "session/sound_bands.h"

namespace cranio::session {

// Everything a session needs, validated by the manager.
struct SessionSetup {
  int64_t id = 0;
  const plugins::LoadedPlugin* hardware = nullptr;
  std::string hardware_config;
  const plugins::LoadedPlugin* perception = nullptr;  // null: none (open loop)
  std::string perception_config;
  const plugins::LoadedPlugin* executor = nullptr;
  json executor_params;  // the executor plugin's load() parameters
  std::vector<planning::Waypoint> main_path, aux_path;  // model frame
  Eigen::Isometry3d T_base_model = Eigen::Isometry3d::Identity();
  LoopLimits limits;
  LoopOptions options;
  std::filesystem::path recording_file;
  json recording_metadata = json::object();
};

class LiveSession {
 public:
  // on_end runs on the pump thread once the session has ended and is stored.
  LiveSession(SessionSetup setup, SessionStore& store, std::function<void(int64_t)> on_end);
  ~LiveSession();
  LiveSession(const LiveSession&) = delete;
  LiveSession& operator=(const LiveSession&) = delete;

  // Instantiates the plugins, starts the hardware, loads the trajectories. Throws
  // std::runtime_error with the plugin's message.
  void arm();
  void start();
  void pause();
  void resume();
  void abort();
  // Returns the control cycle in flight at the request.
  uint64_t estop();

  int64_t id() const { return setup_.id; }
  std::string state() const;
  bool started() const { return loop_ != nullptr; }
  bool ended() const { return ended_.load(); }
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
  void emit(const TelemetryFrame* f, const std::string& type, const json& details);
  void set_state(const std::string& state, const std::string& reason = "");
  void broadcast(const std::string& text);  // never dropped by a slow client
  void finish();
  json frame_json(const TelemetryFrame& f) const;  // with last_bands_ (mutex_ held)

  SessionSetup setup_;
  SessionStore& store_;
  std::function<void(int64_t)> on_end_;
  std::unique_ptr<plugins::PluginInstance> hardware_, perception_, executor_;
  std::unique_ptr<ControlLoop> loop_;
  std::thread pump_thread_;
  std::atomic<bool> ended_{false};

  mutable std::mutex mutex_;  // state_, last_frame_, subscribers_
  std::string state_ = "created";
  std::optional<TelemetryFrame> last_frame_;
  std::array<double, SoundBands::kBands> last_bands_{};
  std::vector<Subscriber> subscribers_;

  // Pump-thread only.
  std::unique_ptr<recording::Writer> writer_;
  int last_phase_ = -1, last_perception_state_ = -1;
  bool last_breakthrough_ = false, last_paused_ = false;
  uint64_t frames_seen_ = 0, truncated_frames_ = 0;
  std::vector<uint8_t> no_labels_;
  SoundBands bands_;
};

}  // namespace cranio::session
