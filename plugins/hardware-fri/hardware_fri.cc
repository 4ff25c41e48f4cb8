// Hardware plugin "fri": a KUKA LBR iiwa 14 over the Fast Robot Interface (an independent
// client of the protocol, see docs/hardware-fri.md), joint-position command mode driven by the
// same servo IK as the simulator, F/T and sound from a SensorSource. Configuration (JSON):
//   {"address": "0.0.0.0", "port": 30200, "urdf": "…/iiwa14.urdf", "tool_length_mm": 150,
//    "watchdog_periods": 3, "max_tcp_speed_mm_s": 20, "max_acceleration_rad_s2": 5,
//    "wait_for_commanding_s": 20, "sensors": {"replay": "file.crec", "loop": true}}
// start() binds the port and waits until the controller's FRI application is commanding;
// cycle() never blocks (see FriLink); safe_stop() holds the robot where it is commanded.
#include <cranio/plugin.hpp>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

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

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read robot description '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class FriHardware {
 public:
  explicit FriHardware(std::string_view config) {
    const json c = config.empty() ? json::object() : json::parse(config, nullptr, false);
    if (c.is_discarded() || !c.is_object())
      throw std::invalid_argument("fri configuration must be a JSON object");
    static const std::set<std::string> kKnown = {
        "address",         "port",       "urdf", "tool_length_mm", "watchdog_periods",
        "max_tcp_speed_mm_s", "max_acceleration_rad_s2", "wait_for_commanding_s", "sensors"};
    for (const auto& [key, value] : c.items())
      if (!kKnown.count(key))
        throw std::invalid_argument("unknown fri configuration key '" + key + "'");
    try {
      address_ = c.value("address", std::string("0.0.0.0"));
      port_ = c.value("port", 30200);
      if (port_ < 0 || port_ > 65535) throw std::invalid_argument("'port' must be 0..65535");
      watchdog_ = c.value("watchdog_periods", 3);
      if (watchdog_ < 2 || watchdog_ > 10)
        throw std::invalid_argument("'watchdog_periods' must be 2..10");
      wait_s_ = c.value("wait_for_commanding_s", 20.0);
      chain_ = std::make_unique<robot::KinematicChain>(robot::KinematicChain::from_urdf(
          read_text(c.value("urdf", std::string(CRANIO_DEFAULT_URDF))), "link_0", "link_ee"));
      chain_->set_tool(robot::spindle_tool(c.value("tool_length_mm", 150.0)));
      for (size_t j = 0; j < 7 && j < chain_->joints().size(); ++j) {
        limits_.lower_rad[j] = chain_->joints()[j].lower_rad;
        limits_.upper_rad[j] = chain_->joints()[j].upper_rad;
        limits_.max_velocity_rad_s[j] = chain_->joints()[j].max_velocity_rad_s;
      }
      limits_.max_tcp_speed_mm_s = c.value("max_tcp_speed_mm_s", 20.0);
      limits_.max_acceleration_rad_s2 = c.value("max_acceleration_rad_s2", 5.0);
      const json s = c.value("sensors", json::object());
      if (s.contains("replay"))
        sensors_ = std::make_unique<cranio::recording::ReplaySensorSource>(
            s["replay"].get<std::string>(), s.value("loop", true));
    } catch (const json::exception& e) {
      throw std::invalid_argument(std::string("fri configuration: ") + e.what());
    } catch (const cranio::recording::RecordingError& e) {
      throw std::invalid_argument(std::string("fri sensors: ") + e.what());
    }
  }

  void start() {
    if (link_) return;
    auto fk = [chain = chain_.get()](const fri::Joints& q) {
      robot::JointVector v(7);
      for (int j = 0; j < 7; ++j) v[j] = q[size_t(j)];
      return Eigen::Vector3d(chain->forward(v).translation());
    };
    try {
      link_ = std::make_unique<fri::FriLink>(address_, uint16_t(port_),
                                             fri::FriClient(limits_, fk, watchdog_));
    } catch (const std::runtime_error& e) {
      throw Error(CRANIO_ERROR_HARDWARE, e.what());
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s_);
    fri::ClientStatus s;
    while (std::chrono::steady_clock::now() < until) {
      if (link_->try_status(&s) && s.state == fri::COMMANDING_ACTIVE && s.have_measurement) {
        q_cmd_ = robot::JointVector(7);
        for (int j = 0; j < 7; ++j) q_cmd_[j] = s.measured_rad[size_t(j)];
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    link_.reset();
    throw Error(CRANIO_ERROR_TIMEOUT,
                "the robot did not reach COMMANDING_ACTIVE within " + std::to_string(wait_s_) +
                    " s (last state " + std::to_string(int(s.state)) +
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
    fb->healthy = status_.fault.empty() && status_.state == fri::COMMANDING_ACTIVE;
    if (!fb->healthy)
      cranio::plugin::set_error(err, status_.fault.empty()
                                         ? "fri: the robot left COMMANDING_ACTIVE"
                                         : ("fri: " + status_.fault).c_str());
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
    if (cmd && cmd->active && fb->healthy && !stopped_) {
      // Servo from what the client really commanded last (its guard may have held it back).
      if (status_.commanding)
        for (int j = 0; j < 7; ++j) q_cmd_[j] = status_.commanded_rad[size_t(j)];
      // The servo IK of the simulator: one 10 ms step from the last command towards the target,
      // the target first pulled within 80 % of the tool-tip speed limit of the commanded pose
      // (ik_step limits joint speeds only; catching up after a lag would be fast).
      Eigen::Isometry3d target = robot::from_abi(cmd->T_base_tcp);
      const Eigen::Vector3d from = chain_->forward(q_cmd_).translation();
      const Eigen::Vector3d step = target.translation() - from;
      const double max_step_mm = 0.8 * limits_.max_tcp_speed_mm_s * 0.01;
      if (step.norm() > max_step_mm) target.translation() = from + step * (max_step_mm / step.norm());
      q_cmd_ = robot::ik_step(*chain_, q_cmd_, target, 0.01);
      fri::Joints q_target{};
      for (int j = 0; j < 7; ++j) q_target[size_t(j)] = q_cmd_[j];
      link_->try_set_target(q_target);
    }
    return CRANIO_OK;
  }

  void safe_stop() {
    stopped_ = true;
    if (link_) link_->request_hold();
  }
  void stop() {
    safe_stop();
    link_.reset();
  }
  std::string truth() const {
    return json{{"simulated", false},
                {"fri",
                 {{"received", status_.received},
                  {"replies", status_.replies},
                  {"foreign", status_.foreign},
                  {"malformed", status_.malformed},
                  {"sequence_gaps", status_.gaps},
                  {"fault", status_.fault}}}}
        .dump();
  }

 private:
  std::string address_;
  int port_ = 30200, watchdog_ = 3;
  double wait_s_ = 20;
  fri::GuardLimits limits_;
  std::unique_ptr<robot::KinematicChain> chain_;
  std::unique_ptr<cranio::recording::SensorSource> sensors_;
  std::unique_ptr<fri::FriLink> link_;
  fri::ClientStatus status_;
  robot::JointVector q_cmd_;
  std::atomic<bool> stopped_{false};
};

using cranio::plugin::self;

CranioStatus hw_start(void* s, CranioError* err) {
  return cranio::plugin::guard(err, [&] { self<FriHardware>(s).start(); });
}
CranioStatus hw_cycle(void* s, const CranioHardwareCommand* cmd, CranioHardwareFeedback* fb,
                      CranioError* err) {
  return cranio::plugin::guard(err, [&] { return self<FriHardware>(s).cycle(cmd, fb, err); });
}
CranioStatus hw_safe_stop(void* s, CranioError* err) {
  return cranio::plugin::guard(err, [&] { self<FriHardware>(s).safe_stop(); });
}
CranioStatus hw_stop(void* s, CranioError* err) {
  return cranio::plugin::guard(err, [&] { self<FriHardware>(s).stop(); });
}
CranioStatus hw_truth(void* s, CranioBuffer* out, CranioError* err) {
  return cranio::plugin::guard(
      err, [&] { cranio::plugin::fill_buffer(out, self<FriHardware>(s).truth()); });
}

const CranioHardwareApi kApi = {
    sizeof(CranioHardwareApi), hw_start, hw_cycle, hw_safe_stop, hw_stop, hw_truth};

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
