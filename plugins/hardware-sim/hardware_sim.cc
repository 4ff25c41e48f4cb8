// Hardware plugin "sim": the simulated LBR iiwa 14 work cell (core/simulation/sim_cell.h).
// The host hands it the session's cell context (set_cell: the planned window, the model, the
// robot description) before start(); the configuration describes only the simulated world.
// The truth is the planned model: a CT's voxels, a two-surface mesh's columns, or the built-in
// phantom analytically — reported as truth_source in the truth report.
// Configuration (all optional):
//   {"seed": 1, "skull_seed": 1, "urdf": "…/iiwa14.urdf" (else the cell context's),
//    "base_to_model": {"translation_mm": [550, 0, 150], "rotation_deg": [0, 0, 0]} (else the
//          window turned to face up, about (550, 0, 150)),
//    "registration_error": {"translation_mm": [0, 0, 0], "rotation_deg": [0, 0, 0]},
//    "truth": {"thickness_bias_mm": 0, "thickness_noise_mm": 0, "noise_seed": seed},
//    "skull_shift": {"translation_mm": [0, 0, 0], "at_s": -1, "ramp_s": 0.5},
//    "ct": {"file": "scan.mha", "bone_threshold": 300, "cortical_threshold": 800} (a scan file
//          as the truth instead of the planned model), "ct_thresholds": {"bone", "cortical"},
//    "window": {"center_mm": [x, y, z], "axis": [0, 0, 1], "radius_mm": 10,
//               "half_width_mm": 14} (else the cell context's),
//    "tool_length_mm": 150, "background_wav": "", "stiffness_n_per_mm": 25,
//    "spindle_rpm": 40000}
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
  const Eigen::Vector3d out(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  if (!out.allFinite()) throw std::invalid_argument("'" + field + "' must be finite");
  return out;
}

const json& object(const json& j, const std::string& field) {
  static const json kEmpty = json::object();
  if (!j.contains(field)) return kEmpty;
  if (!j[field].is_object()) throw std::invalid_argument("'" + field + "' must be an object");
  return j[field];
}

double number(const json& j, const std::string& field, double fallback, double lo, double hi) {
  if (!j.contains(field)) return fallback;
  if (!j[field].is_number()) throw std::invalid_argument("'" + field + "' must be a number");
  const double v = j[field].get<double>();
  if (!(v >= lo && v <= hi))
    throw std::invalid_argument("'" + field + "' must be in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "]");
  return v;
}

Eigen::Isometry3d pose(const json& j, const std::string& field,
                       const Eigen::Vector3d& default_translation) {
  const json& p = object(j, field);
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

json matrix_json(const Eigen::Isometry3d& T) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
  return rows;
}

// The window the dexel truth covers and the truth report's contour, in the model frame.
struct Window {
  std::optional<Eigen::Vector3d> center_mm, axis;
  std::optional<double> radius_mm, half_width_mm;
};

class SimHardware {
 public:
  explicit SimHardware(std::string_view config) {
    try {
      configure(config);
    } catch (const json::exception& e) {
      throw std::invalid_argument(std::string("sim configuration: ") + e.what());
    }
  }

  // The host's cell context: the planned window and the robot description, unless the
  // configuration names its own.
  void set_cell(const CranioCellContext& cell) {
    const Eigen::Vector3d c(cell.window_center_mm[0], cell.window_center_mm[1],
                            cell.window_center_mm[2]);
    const Eigen::Vector3d n(cell.window_axis[0], cell.window_axis[1], cell.window_axis[2]);
    if (!c.allFinite() || !n.allFinite() || !(n.norm() > 0.5) ||
        !(cell.window_radius_mm > 0 && cell.window_radius_mm < 39))
      throw std::invalid_argument("cell context: the window is not finite or out of range");
    if (!window_.center_mm) window_.center_mm = c;
    if (!window_.axis) window_.axis = n.normalized();
    if (!window_.radius_mm) window_.radius_mm = cell.window_radius_mm;
    if (!window_.half_width_mm)
      window_.half_width_mm = std::clamp(*window_.radius_mm + 4, 3.0, 40.0);
    const CranioPose& t = cell.first_tool_pose;
    const Eigen::Quaterniond q(t.quaternion_wxyz[0], t.quaternion_wxyz[1], t.quaternion_wxyz[2],
                               t.quaternion_wxyz[3]);
    if (std::abs(q.norm() - 1) < 1e-3)
      first_tool_rotation_model_ = q.normalized().toRotationMatrix();
    if (urdf_.empty() && cell.robot_urdf) urdf_ = cell.robot_urdf;
    // The head lies with the planned window facing up, as a surgeon positions it for the
    // robot: the window axis turned onto the base's +z about the model origin, which stays at
    // base_to_model's translation (550, 0, 150 by default; the phantom's vertex needs no turn).
    // Only while the host knows no pose: once it has registered the head (a camera saw it in
    // the cell's layout, as cranio-camera renders it), the head stays where it was seen —
    // turning it after registration would move the window away from the plan.
    Eigen::Matrix4d T_host;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) T_host(r, k) = cell.T_base_model[4 * r + k];
    const bool host_knows_pose = !T_host.isIdentity(1e-12);
    if (!base_to_model_given_ && !host_knows_pose)
      params_.T_base_model.linear() =
          Eigen::Quaterniond::FromTwoVectors(*window_.axis, Eigen::Vector3d::UnitZ())
              .toRotationMatrix();
    // A "ct" file in the configuration is the truth it asked for; a truth already taken stays
    // (the host calls set_cell again only to turn the first tool pose about the tool axis).
    if (params_.ct || params_.mesh) return;
    switch (cell.model_kind) {
      case CRANIO_MODEL_CT:
        take_ct(cell);
        break;
      case CRANIO_MODEL_MESH:
        take_mesh(cell);
        break;
      case CRANIO_MODEL_PHANTOM:
        take_phantom(cell);
        break;
      default:
        throw std::invalid_argument("cell context: unknown model kind");
    }
  }

  std::string describe() const {
    return json{{"simulated", true},
                {"T_base_model_true", matrix_json(T_base_true())},
                {"T_flange_tcp", matrix_json(params_.T_flange_tcp)}}
        .dump();
  }

  // Solves the start pose and builds the true skull (the costly part: a dexel grid over the
  // window) once.
  void start() {
    if (!cell_) build();
    stopped_ = false;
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
    const bool stopped = stopped_.load(std::memory_order_acquire);
    std::optional<Eigen::Isometry3d> target;
    if (cmd && cmd->active && !stopped) target = cranio::robot::from_abi(cmd->T_base_tcp);
    const bool spindle = cmd && cmd->spindle_rpm > 0 && !stopped;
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

  // Any thread (the ABI's contract): one atomic store.
  void safe_stop() { stopped_.store(true, std::memory_order_release); }
  void stop() { safe_stop(); }

  std::string truth() const {
    if (!cell_) throw Error(CRANIO_ERROR_NOT_READY, "sim: nothing simulated yet (start() first)");
    const double radius_mm = *window_.radius_mm;
    const auto contour = cell_->contour_truth(radius_mm);
    return json{{"residual_mm", contour.residual_mm},
                {"residual_mean_mm", contour.mean_mm},
                {"residual_max_mm", contour.max_mm},
                {"contour_radius_mm", radius_mm},
                {"flap_free", contour.flap_free},
                {"simulated", true},
                {"truth_source", truth_source_},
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
  Eigen::Isometry3d T_base_true() const { return params_.T_base_model * params_.T_model_true; }

  void configure(std::string_view config) {
    const json c = config.empty() ? json::object() : json::parse(config, nullptr, false);
    if (c.is_discarded() || !c.is_object())
      throw std::invalid_argument("sim configuration must be a JSON object");
    static const std::set<std::string> kKnown = {"seed",
                                                 "skull_seed",
                                                 "urdf",
                                                 "base_to_model",
                                                 "registration_error",
                                                 "truth",
                                                 "skull_shift",
                                                 "ct",
                                                 "ct_thresholds",
                                                 "window",
                                                 "tool_length_mm",
                                                 "background_wav",
                                                 "stiffness_n_per_mm",
                                                 "spindle_rpm"};
    for (const auto& [key, value] : c.items())
      if (!kKnown.count(key))
        throw std::invalid_argument("unknown sim configuration key '" + key + "'");
    if (c.contains("urdf")) urdf_ = read_text(c["urdf"].get<std::string>());
    const double tool_mm = number(c, "tool_length_mm", 150.0, 1, 499);
    sim::SimCellParams& p = params_;
    p.seed = c.value("seed", uint64_t{1});
    p.skull.seed = c.value("skull_seed", uint64_t{1});
    skull_seed_given_ = c.contains("skull_seed");
    p.T_flange_tcp = robot::spindle_tool(tool_mm);
    p.T_base_model = pose(c, "base_to_model", {550, 0, 150});
    base_to_model_given_ = c.contains("base_to_model");
    p.T_model_true = pose(c, "registration_error", Eigen::Vector3d::Zero());
    // The true skull differs from the planning model by a thickness bias and noise.
    const json& truth = object(c, "truth");
    p.skull.thickness_bias_mm = number(truth, "thickness_bias_mm", 0.0, -5, 5);
    p.skull.extra_noise_mm = number(truth, "thickness_noise_mm", 0.0, 0, 5);
    p.skull.extra_noise_seed = truth.value("noise_seed", p.seed);
    const json& shift = object(c, "skull_shift");
    p.skull_shift_mm = vec3(shift, "translation_mm", Eigen::Vector3d::Zero());
    p.skull_shift_at_s = number(shift, "at_s", -1.0, -1, 1e6);
    p.skull_shift_ramp_s = number(shift, "ramp_s", 0.5, 0, 60);
    const json& window = object(c, "window");
    if (window.contains("center_mm"))
      window_.center_mm = vec3(window, "center_mm", Eigen::Vector3d::Zero());
    if (window.contains("axis")) {
      const Eigen::Vector3d a = vec3(window, "axis", Eigen::Vector3d::Zero());
      if (!(a.norm() > 1e-6)) throw std::invalid_argument("'window.axis' must not be zero");
      window_.axis = a.normalized();
    }
    if (window.contains("half_width_mm"))
      window_.half_width_mm = number(window, "half_width_mm", 14, 3, 40);
    if (window.contains("radius_mm")) window_.radius_mm = number(window, "radius_mm", 10, 0.1, 39);
    if (c.contains("ct")) configure_ct(c["ct"]);
    if (c.contains("ct_thresholds")) {
      const json& t = object(c, "ct_thresholds");
      params_.ct_params.bone_threshold = number(t, "bone", 300, -1000, 5000);
      params_.ct_params.cortical_threshold = number(t, "cortical", 800, -1000, 5000);
      thresholds_given_ = true;
    }
    p.stiffness_n_per_mm = number(c, "stiffness_n_per_mm", 25.0, 1, 1000);
    p.cutter.spindle_rpm = number(c, "spindle_rpm", 40000.0, 1000, 100000);
    if (c.contains("background_wav") && !c["background_wav"].get<std::string>().empty())
      p.background = sim::load_wav_mono(c["background_wav"].get<std::string>(), p.sound.rate_hz);
  }

  // The truth is the planned CT's bone: its voxels, copied (the context is the host's).
  void take_ct(const CranioCellContext& cell) {
    if (!cell.volume || !cell.volume->values)
      throw std::invalid_argument("cell context: a CT model without its volume");
    const CranioVolume& v = *cell.volume;
    const size_t n = size_t(std::max(0, v.dims[0])) * size_t(std::max(0, v.dims[1])) *
                     size_t(std::max(0, v.dims[2]));
    Eigen::Matrix3d D;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) D(r, c) = v.direction[3 * r + c];
    params_.ct = std::make_shared<sim::CtVolume>(
        std::array<int, 3>{v.dims[0], v.dims[1], v.dims[2]},
        Eigen::Vector3d(v.origin_mm[0], v.origin_mm[1], v.origin_mm[2]),
        Eigen::Vector3d(v.spacing_mm[0], v.spacing_mm[1], v.spacing_mm[2]), D,
        std::vector<float>(v.values, v.values + n));
    // Bone where the planner saw it: the model's surface threshold (a scan that is not
    // HU-calibrated, like headsq, has its own); the tables 500 above it unless configured.
    const json meta = json::parse(cell.model_json ? cell.model_json : "{}", nullptr, false);
    if (meta.is_object() && meta.contains("volume") && meta["volume"].is_object() &&
        meta["volume"].value("iso_hu", json()).is_number()) {
      const double iso = meta["volume"]["iso_hu"].get<double>();
      if (!thresholds_given_) {
        params_.ct_params.bone_threshold = iso;
        params_.ct_params.cortical_threshold = iso + 500;
      }
    }
    truth_source_ = {{"kind", "ct"},
                     {"model_id", cell.model_id},
                     {"model_name", cell.model_name},
                     {"bone_threshold", params_.ct_params.bone_threshold},
                     {"cortical_threshold", params_.ct_params.cortical_threshold}};
  }

  // The truth is the planned mesh's two surfaces near the window.
  void take_mesh(const CranioCellContext& cell) {
    if (!cell.surface || !cell.surface->vertices_mm || !cell.surface->triangles)
      throw std::invalid_argument("cell context: a mesh model without its surface");
    cranio::geometry::TriangleMesh mesh;
    const CranioMesh& m = *cell.surface;
    mesh.vertices_mm.resize(m.vertex_count);
    for (uint64_t i = 0; i < m.vertex_count; ++i)
      mesh.vertices_mm[i] = {m.vertices_mm[3 * i], m.vertices_mm[3 * i + 1],
                             m.vertices_mm[3 * i + 2]};
    mesh.triangles.resize(m.triangle_count);
    for (uint64_t t = 0; t < m.triangle_count; ++t)
      for (int k = 0; k < 3; ++k) {
        const uint32_t idx = m.triangles[3 * t + size_t(k)];
        if (idx >= m.vertex_count) throw std::invalid_argument("cell context: a bad triangle");
        mesh.triangles[t][size_t(k)] = idx;
      }
    const Eigen::Vector3d c = *window_.center_mm, n = *window_.axis;
    auto columns = std::make_shared<sim::MeshColumns>(mesh, c, n, *window_.half_width_mm + 2);
    // The simulator needs the bone's inner surface: a mesh of the outer surface only (a scan of
    // the head's outside, a face mesh) cannot be milled through.
    if (!columns->column(c, n).bone)
      throw std::invalid_argument(
          "model '" + std::string(cell.model_name) +
          "' has no inner skull surface under the window centre: the simulator mills a CT or a "
          "mesh with outer and inner surfaces");
    params_.mesh = std::move(columns);
    truth_source_ = {
        {"kind", "mesh"}, {"model_id", cell.model_id}, {"model_name", cell.model_name}};
  }

  // The built-in phantom, with the parameters it was made with.
  void take_phantom(const CranioCellContext& cell) {
    const json meta = json::parse(cell.model_json ? cell.model_json : "{}", nullptr, false);
    const json phantom = meta.is_object() ? meta.value("phantom", json::object()) : json::object();
    // The planned phantom, unless the configuration asks for another skull as the truth.
    if (!skull_seed_given_ && phantom.contains("seed") && phantom["seed"].is_number_unsigned())
      params_.skull.seed = phantom["seed"].get<uint64_t>();
    truth_source_ = {{"kind", "phantom"},
                     {"model_id", cell.model_id},
                     {"model_name", cell.model_name},
                     {"skull_seed", params_.skull.seed}};
  }

  // A real scan as the truth instead of the phantom.
  void configure_ct(const json& ct) {
    if (!ct.is_object() || !ct.contains("file") || !ct["file"].is_string())
      throw std::invalid_argument(
          "'ct' must be an object with a 'file' (.mha, .mhd, .nii, .nii.gz)");
    try {
      params_.ct =
          std::make_shared<sim::CtVolume>(sim::CtVolume::read(ct["file"].get<std::string>()));
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(e.what());
    }
    params_.ct_params.bone_threshold = number(ct, "bone_threshold", 300.0, -1000, 3000);
    params_.ct_params.cortical_threshold = number(ct, "cortical_threshold", 800.0, -1000, 3000);
    truth_source_ = {{"kind", "ct_file"}, {"file", ct["file"]}};
  }

  // The window (config or cell context, else the phantom's vertex), the start pose 20 mm
  // above it with the tool along −axis, and the cell.
  void build() {
    if (urdf_.empty()) urdf_ = read_text(CRANIO_DEFAULT_URDF);
    auto chain = robot::KinematicChain::from_urdf(urdf_, "link_0", "link_ee");
    sim::SimCellParams& p = params_;
    const cranio::phantom::PhantomSkull skull(p.skull);
    if (p.ct && (!window_.center_mm || !window_.axis))
      throw std::invalid_argument(
          "a CT truth needs a window (the cell context's or window.center_mm and window.axis)");
    p.window_axis_model = window_.axis.value_or(Eigen::Vector3d::UnitZ());
    p.window_center_model_mm =
        window_.center_mm.value_or(skull.outer_point_mm(p.window_axis_model));
    p.window_half_width_mm = window_.half_width_mm.value_or(14.0);
    if (!window_.radius_mm) window_.radius_mm = std::min(10.0, p.window_half_width_mm - 1);
    if (!(*window_.radius_mm < p.window_half_width_mm))
      throw std::invalid_argument("'window.radius_mm' must be less than half_width_mm");
    chain.set_tool(p.T_flange_tcp);
    const Eigen::Vector3d above =
        p.T_base_model * (p.window_center_model_mm + 20 * p.window_axis_model);
    Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
    start.translation() = above;
    if (first_tool_rotation_model_) {
      // Already turned as T_main begins: the approach is then a straight line, with no turn
      // about the tool axis that could wind the last joint to its limit.
      start.linear() = p.T_base_model.linear() * *first_tool_rotation_model_;
    } else {
      const Eigen::Vector3d y = -(p.T_base_model.linear() * p.window_axis_model);
      Eigen::Vector3d x = Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(y) * y;
      if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY().dot(y) * y;
      x.normalize();
      Eigen::Matrix3d R;
      R << x, y, x.cross(y);
      start.linear() = R;
    }
    const auto ik = robot::solve_ik(chain, start, robot::ready_pose());
    if (!ik.converged)
      throw std::invalid_argument("the robot cannot reach the window (" +
                                  std::to_string(ik.position_error_mm) +
                                  " mm short): move base_to_model");
    audio_.reserve(512);
    feedback_.audio = &audio_;
    cell_ = std::make_unique<sim::SimCell>(chain, p, ik.q);
  }

  std::string urdf_;
  bool skull_seed_given_ = false, thresholds_given_ = false, base_to_model_given_ = false;
  sim::SimCellParams params_;
  Window window_;
  std::optional<Eigen::Matrix3d> first_tool_rotation_model_;
  json truth_source_ = {{"kind", "phantom"}, {"skull_seed", 1}};
  std::unique_ptr<sim::SimCell> cell_;
  std::vector<float> audio_;
  sim::CellFeedback feedback_;
  uint64_t sequence_ = 0;
  int last_label_ = 0;
  std::atomic<bool> stopped_{false};
};

const CranioHardwareApi kApi = cranio::plugin::HardwareTrampolines<SimHardware>::api();

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_HARDWARE,
    0,
    "sim",
    "0.2.0",
    "Simulated LBR iiwa 14 with spindle, F/T sensor and microphone milling the planned skull",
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
