// Hardware plugin "fri": a KUKA LBR iiwa 14 over the Fast Robot Interface (an independent
// client of the protocol, see docs/hardware-fri.md), joint-position command mode driven by the
// same servo IK as the simulator, F/T and sound from a SensorSource. Configuration (JSON; every
// key checked by fri_config.h, ranges in docs/hardware-fri.md):
//   {"controller_address": "172.31.1.147", "controller_port": 30200 (optional, default any),
//    "address": "0.0.0.0", "port": 30200, "urdf": "…/iiwa14.urdf", "tool_length_mm": 150,
//    "watchdog_periods": 3, "max_tcp_speed_mm_s": 20, "max_acceleration_rad_s2": 5,
//    "wait_for_commanding_s": 10, "sensors": {"replay": "file.crec", "loop": true}}
// controller_address is required (start() refuses without it): only that sender is answered.
// start() binds the port and waits until the controller's FRI application is commanding;
// cycle() never blocks (see FriLink) and refuses a non-finite or non-unit Cartesian target or a
// non-finite feed before the IK (fault, hold).
//
// Threads: safe_stop() is thread-safe — callable from any thread, at any time, repeatedly,
// concurrently with start() and cycle(). It only sets an atomic flag: start() returns within a
// few ms ("start cancelled by a safe stop"), cycle() sends no new target, and the link's receive
// thread holds the robot from its next reply on even if the control thread is stuck. A safe
// stop latches for the instance's life (a later start() refuses). start(), cycle(), stop() and
// truth() are called by one thread at a time, as the host does.
#include <cranio/plugin.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "fri_config.h"
#include "fri_link.h"
#include "recording/sensor_source.h"
#include "robot/abi_pose.h"
#include "robot/cell_layout.h"
#include "robot/inverse_kinematics.h"

namespace {

using cranio::plugin::Error;
using nlohmann::json;
namespace robot = cranio::robot;
namespace fri = cranio::fri;

// A quaternion from the executor is unit to rounding; 1e-3 still admits one written with six
// significant digits, and refuses a zero, a scaled or a garbage one that normalising would hide.
constexpr double kUnitQuaternionTolerance = 1e-3;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("fri configuration: cannot read 'urdf' '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// "fri: " + reason into the error, without allocating (the control thread's path).
void set_fri_error(CranioError* err, std::string_view reason) {
  if (!err) return;
  std::snprintf(err->message, CRANIO_ERROR_MESSAGE_CAPACITY, "fri: %.*s", int(reason.size()),
                reason.data());
}

// Why an active command cannot go to the IK, or nullptr. `detail` receives |q| for the message.
const char* unusable_command(const CranioHardwareCommand& c, char* detail, size_t detail_size) {
  for (double x : c.T_base_tcp.position_mm)
    if (!std::isfinite(x)) return "the Cartesian target's position is not finite";
  double norm2 = 0;
  for (double x : c.T_base_tcp.quaternion_wxyz) {
    if (!std::isfinite(x)) return "the Cartesian target's quaternion is not finite";
    norm2 += x * x;
  }
  if (!(std::abs(std::sqrt(norm2) - 1) <= kUnitQuaternionTolerance)) {
    std::snprintf(detail, detail_size, "the Cartesian target's quaternion is not unit (|q| = %g)",
                  std::sqrt(norm2));
    return detail;
  }
  if (!(std::isfinite(c.feed_mm_s) && c.feed_mm_s >= 0))
    return "the commanded feed is not a finite speed >= 0";
  if (!std::isfinite(c.spindle_rpm)) return "the commanded spindle speed is not finite";
  return nullptr;
}

class FriHardware {
 public:
  explicit FriHardware(std::string_view config)
      : config_(fri::parse_fri_config(config, CRANIO_DEFAULT_URDF)) {
    const json c = json::parse(config.empty() ? std::string_view("{}") : config, nullptr, false);
    urdf_given_ = c.is_object() && c.contains("urdf");
    use_chain(read_text(config_.urdf), "'urdf' " + config_.urdf);
    limits_.max_tcp_speed_mm_s = config_.max_tcp_speed_mm_s;
    limits_.max_acceleration_rad_s2 = config_.max_acceleration_rad_s2;
    try {
      if (!config_.sensors_replay.empty())
        sensors_ = std::make_unique<cranio::recording::ReplaySensorSource>(config_.sensors_replay,
                                                                           config_.sensors_loop);
    } catch (const cranio::recording::RecordingError& e) {
      throw std::invalid_argument(std::string("fri configuration: 'sensors': ") + e.what());
    }
  }

  // The cell's robot description, unless the configuration named its own.
  void set_cell(const CranioCellContext& cell) {
    if (link_) throw Error(CRANIO_ERROR_NOT_READY, "fri: the cell context comes before start()");
    if (!urdf_given_ && cell.robot_urdf && *cell.robot_urdf)
      use_chain(cell.robot_urdf, "the cell's robot description");
  }

  void start() {
    if (link_) return;
    if (stop_requested_) throw Error(CRANIO_ERROR_HARDWARE, "start cancelled by a safe stop");
    if (config_.controller_address.empty())
      throw Error(CRANIO_ERROR_INVALID_ARGUMENT,
                  "fri configuration: 'controller_address' is required (the robot controller's "
                  "IPv4 address, KUKA's default 172.31.1.147; docs/hardware-fri.md)");
    open_link();
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::duration<double>(config_.wait_for_commanding_s);
    fri::ClientStatus s;
    while (std::chrono::steady_clock::now() < until) {
      if (stop_requested_) {
        link_.reset();
        throw Error(CRANIO_ERROR_HARDWARE, "start cancelled by a safe stop");
      }
      if (link_->try_status(&s) && s.state == fri::COMMANDING_ACTIVE && s.have_measurement) {
        status_ = s;  // the first cycle may find the link busy: start from this one
        q_cmd_ = robot::JointVector(7);
        for (int j = 0; j < 7; ++j) q_cmd_[j] = s.measured_rad[size_t(j)];
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    link_.reset();
    throw Error(CRANIO_ERROR_TIMEOUT,
                "the robot did not reach COMMANDING_ACTIVE within " +
                    std::to_string(config_.wait_for_commanding_s) + " s (last state " +
                    std::to_string(int(s.state)) +
                    "): start the FRI application on the controller (docs/hardware-fri.md)");
  }

  CranioStatus cycle(const CranioHardwareCommand* cmd, CranioHardwareFeedback* fb,
                     CranioError* err) {
    if (!link_) {
      cranio::plugin::set_error(err, "fri: start() first");
      return CRANIO_ERROR_NOT_READY;
    }
    if (!fb) {
      cranio::plugin::set_error(err, "fri: feedback is null");
      return CRANIO_ERROR_INVALID_ARGUMENT;
    }
    link_->try_status(&status_);  // busy: keep the last one (its sequence then shows stale)
    fb->healthy =
        fault_.empty() && status_.fault.empty() && status_.state == fri::COMMANDING_ACTIVE;
    if (!fb->healthy)
      set_fri_error(err, !fault_.empty()          ? std::string_view(fault_)
                         : !status_.fault.empty() ? std::string_view(status_.fault)
                                                  : "the robot left COMMANDING_ACTIVE");
    fill_feedback(fb);
    if (cmd && cmd->active && fb->healthy && !stop_requested_) {
      char detail[96];
      if (const char* why = unusable_command(*cmd, detail, sizeof detail)) {
        fault_ = why;  // latched; the receive thread holds the last good command
        link_->request_hold();
        fb->healthy = 0;
        set_fri_error(err, fault_);
        return CRANIO_OK;
      }
      servo(*cmd);
    }
    return CRANIO_OK;
  }

  void safe_stop() noexcept { stop_requested_.store(true); }
  void stop() {
    safe_stop();
    link_.reset();
  }
  // Real hardware; the tool it carries, so the host can turn the burr for joint margins.
  std::string describe() const {
    const Eigen::Matrix4d M = robot::spindle_tool(config_.tool_length_mm).matrix();
    json rows = json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
    return json{{"simulated", false}, {"T_flange_tcp", rows}}.dump();
  }

  std::string truth() const {
    return json{{"simulated", false},
                {"fri",
                 {{"received", status_.received},
                  {"replies", status_.replies},
                  {"foreign", status_.foreign},
                  {"malformed", status_.malformed},
                  {"sequence_gaps", status_.gaps},
                  {"fault", fault_.empty() ? status_.fault : fault_}}}}
        .dump();
  }

 private:
  void open_link() {
    auto fk = [chain = chain_.get()](const fri::Joints& q) {
      robot::JointVector v(7);
      for (int j = 0; j < 7; ++j) v[j] = q[size_t(j)];
      return Eigen::Vector3d(chain->forward(v).translation());
    };
    fri::LinkEndpoints ends;
    ends.local_address = config_.address;
    ends.local_port = uint16_t(config_.port);
    ends.controller_address = config_.controller_address;
    ends.controller_port = uint16_t(config_.controller_port);
    try {
      link_ = std::make_unique<fri::FriLink>(
          ends, fri::FriClient(limits_, fk, config_.watchdog_periods), &stop_requested_);
    } catch (const std::runtime_error& e) {
      throw Error(CRANIO_ERROR_HARDWARE, e.what());
    }
  }

  void fill_feedback(CranioHardwareFeedback* fb) {
    fb->time_s = double(status_.received) * status_.send_period_s;
    fb->sequence = status_.received;
    robot::JointVector q(7);
    for (int j = 0; j < 7; ++j) {
      q[j] = status_.measured_rad[size_t(j)];
      fb->joint_position_rad[j] = q[j];
    }
    fb->T_base_tcp = robot::to_abi(chain_->forward(q));
    size_t nw = 0, na = 0;
    if (sensors_ && fb->wrench && fb->audio) {
      sensors_->next_cycle(fb->wrench, fb->wrench_capacity, &nw, fb->audio, fb->audio_capacity,
                           &na);
      fb->wrench_rate_hz = sensors_->wrench_rate_hz();
      fb->audio_rate_hz = sensors_->audio_rate_hz();
    }
    fb->wrench_count = nw;
    fb->audio_count = na;
  }

  // The servo IK of the simulator: one 10 ms step from the last command towards the target, the
  // target first pulled within 80 % of the tool-tip speed limit of the commanded pose (ik_step
  // limits joint speeds only; catching up after a lag would be fast).
  void servo(const CranioHardwareCommand& cmd) {
    // Servo from the last command, or — when the client's guard held it back — from what the
    // client really commanded. Resyncing every cycle would start each IK step from a command
    // one robot period old and apply its correction twice: the planned-path test walked 60 mm
    // off the path that way after T_aux's 5° turn.
    if (status_.commanding) {
      double behind_rad = 0;
      for (int j = 0; j < 7; ++j)
        behind_rad = std::max(behind_rad, std::abs(q_cmd_[j] - status_.commanded_rad[size_t(j)]));
      if (!(behind_rad <= kResyncRad))
        for (int j = 0; j < 7; ++j) q_cmd_[j] = status_.commanded_rad[size_t(j)];
    }
    Eigen::Isometry3d target = robot::from_abi(cmd.T_base_tcp);
    q_cmd_ = robot::ik_step(*chain_, q_cmd_, target, 0.01);
    fri::Joints q_target{};
    for (int j = 0; j < 7; ++j) q_target[size_t(j)] = q_cmd_[j];
    link_->try_set_target(q_target);  // a non-finite IK result faults in the client's guard
  }

  // A command this far (any joint) from what the client sent is one the guard held back.
  static constexpr double kResyncRad = 0.01;
  fri::FriConfig config_;
  fri::GuardLimits limits_;
  std::unique_ptr<robot::KinematicChain> chain_;
  // The kinematics (and the guard's joint limits) from a robot description.
  void use_chain(const std::string& urdf, const std::string& source) {
    try {
      chain_ = std::make_unique<robot::KinematicChain>(
          robot::KinematicChain::from_urdf(urdf, "link_0", "link_ee"));
    } catch (const std::exception& e) {
      throw std::invalid_argument("fri configuration: " + source + ": " + e.what());
    }
    chain_->set_tool(robot::spindle_tool(config_.tool_length_mm));
    if (chain_->joints().size() != 7)
      throw std::invalid_argument("fri configuration: " + source +
                                  " must describe 7 joints (an iiwa)");
    for (size_t j = 0; j < 7; ++j) {
      limits_.lower_rad[j] = chain_->joints()[j].lower_rad;
      limits_.upper_rad[j] = chain_->joints()[j].upper_rad;
      limits_.max_velocity_rad_s[j] = chain_->joints()[j].max_velocity_rad_s;
    }
  }

  bool urdf_given_ = false;
  std::unique_ptr<cranio::recording::SensorSource> sensors_;
  // Before link_: the link's receive thread reads it until the link is destroyed.
  std::atomic<bool> stop_requested_{false};
  std::unique_ptr<fri::FriLink> link_;
  fri::ClientStatus status_;
  std::string fault_;  // the plugin's own refusal of a command; empty while healthy
  robot::JointVector q_cmd_;
};

const CranioHardwareApi kApi = cranio::plugin::HardwareTrampolines<FriHardware>::api();

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_HARDWARE,
    0,
    "fri",
    "0.1.0",
    "KUKA LBR iiwa 14 over FRI (independent client; joint-position commanding)",
    nullptr,
    nullptr,
    cranio::plugin::create_instance<FriHardware>,
    cranio::plugin::destroy_instance<FriHardware>,
    cranio::plugin::free_buffer,
    &kApi,
};

}  // namespace

extern "C" CRANIO_PLUGIN_EXPORT const CranioPluginDescriptor* cranio_plugin_entry(void) {
  return &kDescriptor;
}
