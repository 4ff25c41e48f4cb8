// Hardware plugin "sim": the simulated LBR iiwa 14 work cell (core/simulation/sim_cell.h) with
// a phantom skull as the patient. Configuration (all optional):
//   {"seed": 1, "skull_seed": 1, "urdf": "…/iiwa14.urdf",
//    "base_to_model": {"translation_mm": [550, 0, 150], "rotation_deg": [0, 0, 0]},
//    "registration_error": {"translation_mm": [0, 0, 0], "rotation_deg": [0, 0, 0]},
//    "window": {"center_mm": [x, y, z], "axis": [0, 0, 1]}, "tool_length_mm": 150,
//    "background_wav": "", "stiffness_n_per_mm": 25, "spindle_rpm": 40000}
// Rotations are roll-pitch-yaw in degrees (x, then y, then z, fixed axes).
#include <cranio/plugin.hpp>

#include <atomic>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "robot/abi_pose.h"
#include "robot/cell_layout.h"
#include "robot/inverse_kinematics.h"
#include "simulation/sim_cell.h"

namespace {

using cranio::plugin::Error;
using nlohmann::json;
namespace sim = cranio::simulation;
namespace robot = cranio::robot;

Eigen::Vector3d vec3(const json& j, const std::string& field, const Eigen::Vector3d& fallback) {
  if (!j.contains(field)) return fallback;
  const json& v = j[field];
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
    throw std::invalid_argument("'" + field + "' must be an array of three numbers");
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

Eigen::Isometry3d pose(const json& j, const std::string& field,
                       const Eigen::Vector3d& default_translation) {
  const json p = j.value(field, json::object());
  if (!p.is_object()) throw std::invalid_argument("'" + field + "' must be an object");
  const Eigen::Vector3d t = vec3(p, "translation_mm", default_translation);
  const Eigen::Vector3d rpy = vec3(p, "rotation_deg", Eigen::Vector3d::Zero()) * M_PI / 180;
  return Eigen::Translation3d(t) * Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX());
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read robot description '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class SimHardware {
 public:
  explicit SimHardware(std::string_view config) {
    try {
      configure(config);
    } catch (const json::exception& e) {
      throw std::invalid_argument(std::string("sim configuration: ") + e.what());
    }
  }

  void configure(std::string_view config) {
    const json c = config.empty() ? json::object() : json::parse(config, nullptr, false);
    if (c.is_discarded() || !c.is_object())
      throw std::invalid_argument("sim configuration must be a JSON object");
    static const std::set<std::string> kKnown = {
        "seed",   "skull_seed",     "urdf",           "base_to_model",      "registration_error",
        "window", "tool_length_mm", "background_wav", "stiffness_n_per_mm", "spindle_rpm"};
    for (const auto& [key, value] : c.items())
      if (!kKnown.count(key))
        throw std::invalid_argument("unknown sim configuration key '" + key + "'");
    auto chain = robot::KinematicChain::from_urdf(
        read_text(c.value("urdf", std::string(CRANIO_DEFAULT_URDF))), "link_0", "link_ee");
    const double tool_mm = c.value("tool_length_mm", 150.0);
    if (!(tool_mm > 0 && tool_mm < 500))
      throw std::invalid_argument("'tool_length_mm' must be in (0, 500)");
    sim::SimCellParams p;
    p.seed = c.value("seed", uint64_t{1});
    p.skull.seed = c.value("skull_seed", uint64_t{1});
    p.T_flange_tcp = robot::spindle_tool(tool_mm);
    p.T_base_model = pose(c, "base_to_model", {550, 0, 150});
    p.T_model_true = pose(c, "registration_error", Eigen::Vector3d::Zero());
    // The true skull differs from the planning model by a thickness bias and noise.
    const json truth = c.value("truth", json::object());
    if (!truth.is_object()) throw std::invalid_argument("'truth' must be an object");
    p.skull.thickness_bias_mm = truth.value("thickness_bias_mm", 0.0);
    p.skull.extra_noise_mm = truth.value("thickness_noise_mm", 0.0);
    p.skull.extra_noise_seed = truth.value("noise_seed", p.seed);
    const json shift = c.value("skull_shift", json::object());
    if (!shift.is_object()) throw std::invalid_argument("'skull_shift' must be an object");
    p.skull_shift_mm = vec3(shift, "translation_mm", Eigen::Vector3d::Zero());
    p.skull_shift_at_s = shift.value("at_s", -1.0);
    p.skull_shift_ramp_s = shift.value("ramp_s", 0.5);
    const json window = c.value("window", json::object());
    // A real scan as the truth instead of the phantom.
    if (c.contains("ct")) {
      const json ct = c["ct"];
      if (!ct.is_object() || !ct.contains("file") || !ct["file"].is_string())
        throw std::invalid_argument(
            "'ct' must be an object with a 'file' (.mha, .mhd, .nii, .nii.gz)");
      if (!window.contains("center_mm") || !window.contains("axis"))
        throw std::invalid_argument(
            "a CT truth needs window.center_mm and window.axis (model frame of the scan)");
      try {
        p.ct = std::make_shared<sim::CtVolume>(sim::CtVolume::read(ct["file"].get<std::string>()));
      } catch (const std::runtime_error& e) {
        throw std::invalid_argument(e.what());
      }
      p.ct_params.bone_threshold = ct.value("bone_threshold", 300.0);
      p.ct_params.cortical_threshold = ct.value("cortical_threshold", 800.0);
    }
    const cranio::phantom::PhantomSkull skull(p.skull);
    p.window_axis_model = vec3(window, "axis", Eigen::Vector3d::UnitZ()).normalized();
    p.window_center_model_mm = vec3(window, "center_mm", skull.outer_point_mm(p.window_axis_model));
    p.window_half_width_mm = window.value("half_width_mm", 14.0);
    if (!(p.window_half_width_mm >= 3 && p.window_half_width_mm <= 40))
      throw std::invalid_argument("'window.half_width_mm' must be in [3, 40]");
    contour_radius_mm_ = window.value("radius_mm", std::min(10.0, p.window_half_width_mm - 1));
    if (!(contour_radius_mm_ > 0 && contour_radius_mm_ < p.window_half_width_mm))
      throw std::invalid_argument("'window.radius_mm' must be in (0, half_width_mm)");
    p.stiffness_n_per_mm = c.value("stiffness_n_per_mm", 25.0);
    p.cutter.spindle_rpm = c.value("spindle_rpm", 40000.0);
    if (c.contains("background_wav") && !c["background_wav"].get<std::string>().empty())
      p.background = sim::load_wav_mono(c["background_wav"].get<std::string>(), p.sound.rate_hz);
    chain.set_tool(p.T_flange_tcp);
    // Start 20 mm above the window, tool along −axis.
    const Eigen::Vector3d above =
        p.T_base_model * (p.window_center_model_mm + 20 * p.window_axis_model);
    const Eigen::Vector3d y = -(p.T_base_model.linear() * p.window_axis_model);
    Eigen::Vector3d x = Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(y) * y;
    if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY().dot(y) * y;
    x.normalize();
    Eigen::Matrix3d R;
    R << x, y, x.cross(y);
    Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
    start.linear() = R;
    start.translation() = above;
    const auto ik = robot::solve_ik(chain, start, robot::ready_pose());
    if (!ik.converged)
      throw std::invalid_argument("the robot cannot reach the window (" +
                                  std::to_string(ik.position_error_mm) +
                                  " mm short): move base_to_model");
    chain_ = std::make_unique<robot::KinematicChain>(chain);
    params_ = p;
    q0_ = ik.q;
    audio_.reserve(512);
    feedback_.audio = &audio_;
  }

  CranioStatus cycle(const CranioHardwareCommand* cmd, CranioHardwareFeedback* fb,
                     CranioError* err) {
    if (!cell_) {
      cranio::plugin::set_error(err, "sim: start() first");
      return CRANIO_ERROR_NOT_READY;
    }
    if (!fb || fb->wrench_capacity < sim::SimCell::kSubsteps || fb->audio_capacity < 442 ||
        !fb->wrench || !fb->audio) {
      cranio::plugin::set_error(
          err, "feedback buffers too small: need wrench >= 10 samples, audio >= 442");
      return CRANIO_ERROR_BUFFER_TOO_SMALL;
    }
    std::optional<Eigen::Isometry3d> target;
    bool spindle = false;
    if (cmd && cmd->active && !stopped_) {
      target = cranio::robot::from_abi(cmd->T_base_tcp);
    }
    spindle = cmd && cmd->spindle_rpm > 0 && !stopped_;
    cell_->cycle(target, spindle, &feedback_);
    fb->healthy = 1;
    fb->time_s = feedback_.time_s;
    fb->sequence = ++sequence_;
    for (int i = 0; i < 7; ++i) fb->joint_position_rad[i] = feedback_.q[i];
    fb->T_base_tcp = cranio::robot::to_abi(feedback_.T_base_tcp);
    for (int s = 0; s < feedback_.wrench_count; ++s)
      for (int k = 0; k < 6; ++k)
        fb->wrench[6 * s + k] = feedback_.wrench[static_cast<size_t>(s)][static_cast<size_t>(k)];
    fb->wrench_count = static_cast<uint64_t>(feedback_.wrench_count);
    fb->wrench_rate_hz = 1000;
    for (size_t i = 0; i < audio_.size(); ++i) fb->audio[i] = audio_[i];
    fb->audio_count = audio_.size();
    fb->audio_rate_hz = 44100;
    last_label_ = feedback_.truth_label;
    return CRANIO_OK;
  }

  void safe_stop() { stopped_ = true; }
  // Builds the true skull (the costly part: a dexel grid over the window) once.
  void start() {
    if (!cell_) cell_ = std::make_unique<sim::SimCell>(*chain_, params_, q0_);
    stopped_ = false;
  }

  std::string truth() const {
    if (!cell_) throw Error(CRANIO_ERROR_NOT_READY, "sim: nothing simulated yet (start() first)");
    const auto contour = cell_->contour_truth(contour_radius_mm_);
    return json{{"residual_mm", contour.residual_mm},
                {"residual_mean_mm", contour.mean_mm},
                {"residual_max_mm", contour.max_mm},
                {"contour_radius_mm", contour_radius_mm_},
                {"flap_free", contour.flap_free},
                {"simulated", true},
                {"time_s", cell_->time_s()},
                {"dura_exposed", cell_->dura_exposed()},
                {"breakthrough_time_s", cell_->breakthrough_time_s()},
                {"max_penetration_mm", cell_->max_penetration_mm()},
                {"overshoot_mm", cell_->overshoot_mm()},
                {"dural_injury", cell_->dural_injury()},
                {"removed_mm3", cell_->bone().total_removed_mm3()},
                {"label", last_label_}}
        .dump();
  }

 private:
  std::unique_ptr<robot::KinematicChain> chain_;
  sim::SimCellParams params_;
  robot::JointVector q0_;
  std::unique_ptr<sim::SimCell> cell_;
  std::vector<float> audio_;
  sim::CellFeedback feedback_;
  uint64_t sequence_ = 0;
  int last_label_ = 0;
  double contour_radius_mm_ = 10;
  std::atomic<bool> stopped_{false};
};

CranioStatus hw_start(void* self, CranioError* err) {
  return cranio::plugin::guard(err, [&] { cranio::plugin::self<SimHardware>(self).start(); });
}
CranioStatus hw_cycle(void* self, const CranioHardwareCommand* cmd, CranioHardwareFeedback* fb,
                      CranioError* err) {
  return cranio::plugin::guard(
      err, [&] { return cranio::plugin::self<SimHardware>(self).cycle(cmd, fb, err); });
}
CranioStatus hw_safe_stop(void* self, CranioError* err) {
  return cranio::plugin::guard(err, [&] { cranio::plugin::self<SimHardware>(self).safe_stop(); });
}
CranioStatus hw_stop(void* self, CranioError* err) {
  return cranio::plugin::guard(err, [&] { cranio::plugin::self<SimHardware>(self).safe_stop(); });
}
CranioStatus hw_truth(void* self, CranioBuffer* out, CranioError* err) {
  return cranio::plugin::guard(err, [&] {
    cranio::plugin::fill_buffer(out, cranio::plugin::self<SimHardware>(self).truth());
  });
}

const CranioHardwareApi kApi = {
    sizeof(CranioHardwareApi), hw_start, hw_cycle, hw_safe_stop, hw_stop, hw_truth};

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_HARDWARE,
    0,
    "sim",
    "0.1.0",
    "Simulated LBR iiwa 14 with spindle, F/T sensor and microphone milling a phantom skull",
    nullptr,
    nullptr,
    cranio::plugin::create_instance<SimHardware>,
    cranio::plugin::destroy_instance<SimHardware>,
    cranio::plugin::free_buffer,
    &kApi,
};

}  // namespace

extern "C" CRANIO_PLUGIN_EXPORT const CranioPluginDescriptor* cranio_plugin_entry(void) {
  return &kDescriptor;
}
