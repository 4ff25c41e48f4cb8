// Executor plugins "projection", "stop" and "open_loop" (one source, built three times with
// CRANIO_EXECUTOR_STRATEGY): the strategies of core/execution/executor.h behind the ABI.
// load() params JSON: {"v_set_mm_s", "v_safe_mm_s", "xi_safe", "accel_mm_s2", "retract_mm",
// "retract_mm_s", "n_model": [x, y, z]} — all optional; n_model is the window axis out of the
// skull in the model frame (the plan's n); without it, the normal of T_aux's best-fit plane,
// turned to the side T_main starts on.
#include <algorithm>
#include <cranio/plugin.hpp>
#include <cstddef>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "execution/executor.h"
#include "robot/abi_pose.h"

// The 1.1 layout ended where the 1.2 fields begin (the size checks in step() rely on it).
static_assert(offsetof(CranioExecutorOutput, rearm_perception) == 136);

namespace {

using namespace cranio::execution;
using nlohmann::json;

using cranio::robot::from_abi;
using cranio::robot::to_abi;

Path to_base(const CranioTrajectory* t, const Eigen::Isometry3d& T_base_model, const char* name) {
  if (t == nullptr || t->count < 2 || t->waypoints == nullptr)
    throw std::invalid_argument(std::string(name) + " needs at least two waypoints");
  std::vector<PathPoint> points;
  points.reserve(t->count);
  for (uint64_t i = 0; i < t->count; ++i) {
    const Eigen::Isometry3d T = T_base_model * from_abi(t->waypoints[i].pose);
    points.push_back(
        {T.translation(), Eigen::Quaterniond(T.linear()), 0, t->waypoints[i].progress});
    // ABI 1.5 (an older host sends 0 there: no clearance, every arc's ring trusted).
    points.back().clearance_mm = std::max(0, t->waypoints[i].clearance_um) * 1e-3;
  }
  try {
    return Path(std::move(points));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(name) + ": " + e.what());
  }
}

Eigen::Vector3d estimate_axis(const Path& main, const Path& aux) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : aux.points()) mean += p.p_mm;
  mean /= static_cast<double>(aux.points().size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : aux.points()) cov += (p.p_mm - mean) * (p.p_mm - mean).transpose();
  Eigen::Vector3d n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  if ((main.points().front().p_mm - mean).dot(n) < 0) n = -n;
  return n.normalized();
}

class Executor {
 public:
  explicit Executor(std::string_view config) : impl_(CRANIO_EXECUTOR_STRATEGY) {
    if (config.empty()) return;
    const json c = json::parse(config, nullptr, false);
    if (c.is_discarded() || !c.is_object())
      throw std::invalid_argument("executor configuration must be a JSON object");
    for (const auto& [key, value] : c.items())
      throw std::invalid_argument(
          "executor takes its parameters at load; unknown configuration key '" + key + "'");
  }

  void load(const CranioTrajectory* main_path, const CranioTrajectory* aux_path, const double* T16,
            std::string_view params_json) {
    if (T16 == nullptr) throw std::invalid_argument("T_base_model is null");
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) M(r, c) = T16[4 * r + c];
    if (!M.allFinite() || (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9 ||
        (M.topLeftCorner<3, 3>().transpose() * M.topLeftCorner<3, 3>() -
         Eigen::Matrix3d::Identity())
                .norm() > 1e-6)
      throw std::invalid_argument("T_base_model is not a rigid transform (row-major 4x4, mm)");
    const Eigen::Isometry3d T(M);
    json params = params_json.empty() ? json::object() : json::parse(params_json, nullptr, false);
    if (params.is_discarded() || !params.is_object())
      throw std::invalid_argument("executor parameters must be a JSON object");
    Eigen::Vector3d n_model = Eigen::Vector3d::Zero();
    bool has_n = false;
    if (params.contains("n_model")) {
      const auto& n = params["n_model"];
      if (!n.is_array() || n.size() != 3 || !n[0].is_number() || !n[1].is_number() ||
          !n[2].is_number())
        throw std::invalid_argument("executor.n_model must be [x, y, z]");
      n_model = Eigen::Vector3d(n[0].get<double>(), n[1].get<double>(), n[2].get<double>());
      if (!(n_model.norm() > 1e-9))
        throw std::invalid_argument("executor.n_model must not be zero");
      has_n = true;
      params.erase("n_model");
    }
    const ExecutorParams p = ExecutorParams::from_json(params);
    Path main = to_base(main_path, T, "T_main"), aux = to_base(aux_path, T, "T_aux");
    const Eigen::Vector3d n =
        has_n ? (T.linear() * n_model).normalized() : estimate_axis(main, aux);
    impl_.load(std::move(main), std::move(aux), n, p);
  }

  void limits(CranioExecutorLimits* out) const {
    if (!impl_.loaded())
      throw cranio::plugin::Error(CRANIO_ERROR_NOT_READY, "executor: load first");
    if (out == nullptr || out->struct_size < sizeof(CranioExecutorLimits))
      throw std::invalid_argument("executor limits struct is null or too small");
    out->max_depth_below_aux_mm = impl_.max_depth_below_aux_mm();
    out->max_feed_mm_s = impl_.max_feed_mm_s();
  }

  CranioStatus step(const CranioExecutorInput* in, CranioExecutorOutput* out, CranioError* error) {
    if (!impl_.loaded()) {
      cranio::plugin::set_error(error, "executor has no trajectories: call load first");
      return CRANIO_ERROR_NOT_READY;
    }
    // The 1.0 layouts end at `perception` and `delta_mm`; later fields are read when present.
    if (in == nullptr || out == nullptr ||
        in->struct_size < offsetof(CranioExecutorInput, perception) + sizeof(void*) ||
        out->struct_size < offsetof(CranioExecutorOutput, delta_mm) + sizeof(out->delta_mm)) {
      cranio::plugin::set_error(error, "executor input or output is null or too small");
      return CRANIO_ERROR_INVALID_ARGUMENT;
    }
    if (!(in->dt_s > 0 && in->dt_s < 1)) {
      cranio::plugin::set_error(error, "dt_s must be in (0, 1) s");
      return CRANIO_ERROR_INVALID_ARGUMENT;
    }
    ExecutorInput x;
    x.dt_s = in->dt_s;
    x.T_base_tcp = from_abi(in->T_base_tcp);
    if (in->perception) {
      x.perception_state = static_cast<int>(in->perception->state);
      // O_t[4], before the filter's lock: the per-arc through-signal of completion by sensing.
      x.through_p = in->perception->raw_posterior[CRANIO_STATE_BREAKTHROUGH];
    }
    // A 1.0 host's input ends before the sensed fields: the executor then runs without them.
    if (in->struct_size >= offsetof(CranioExecutorInput, reserved2) && in->sensed) {
      x.force_n = in->force_n;
      x.sound_rms = in->sound_rms;
    }
    if (in->struct_size >= offsetof(CranioExecutorInput, reserved3) && in->ring_sensed) {  // 1.4
      x.ring_amplitude = in->ring_amplitude;
      x.ring_reference_amplitude = in->ring_reference_amplitude;
    }
    ExecutorOutput y;
    impl_.step(x, &y);
    out->phase = static_cast<CranioExecutorPhase>(y.phase);
    out->T_base_tcp_target = to_abi(y.T_base_target);
    out->feed_mm_s = y.feed_mm_s;
    out->progress = y.xi;
    out->breakthrough = y.breakthrough;
    for (int i = 0; i < 3; ++i) out->delta_mm[i] = y.delta_mm[i];
    if (out->struct_size >= offsetof(CranioExecutorOutput, rearm_perception)) {  // 1.1
      out->pass = y.pass;
      out->contact = y.contact;
      out->sensed_free = y.sensed_free;
      out->arc_offset_max_mm = y.arc_offset_max_mm;
    }
    if (out->struct_size >= sizeof(CranioExecutorOutput)) {  // 1.2
      out->rearm_perception = y.rearm_perception;
      out->refused_calls = y.refused_calls;
    }
    return CRANIO_OK;
  }

 private:
  ClosedLoopExecutor impl_;
};

CranioStatus load(void* self, const CranioTrajectory* main_path, const CranioTrajectory* aux_path,
                  const double T_base_model[16], const char* params, size_t size,
                  CranioError* error) {
  return cranio::plugin::guard(error, [&] {
    cranio::plugin::self<Executor>(self).load(
        main_path, aux_path, T_base_model,
        params ? std::string_view(params, size) : std::string_view());
  });
}

// Behind guard like every entry point: an exception in a control cycle (a non-finite pose)
// becomes a status the control loop trips on, never std::terminate.
CranioStatus step(void* self, const CranioExecutorInput* in, CranioExecutorOutput* out,
                  CranioError* error) {
  return cranio::plugin::guard(
      error, [&] { return cranio::plugin::self<Executor>(self).step(in, out, error); });
}

CranioStatus limits(void* self, CranioExecutorLimits* out, CranioError* error) {
  return cranio::plugin::guard(error, [&] { cranio::plugin::self<Executor>(self).limits(out); });
}

const CranioExecutorApi kApi = {sizeof(CranioExecutorApi), load, step, limits};

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_EXECUTOR,
    0,
    CRANIO_EXECUTOR_NAME,
    "1.0.0",
    CRANIO_EXECUTOR_DESCRIPTION,
    nullptr,
    nullptr,
    cranio::plugin::create_instance<Executor>,
    cranio::plugin::destroy_instance<Executor>,
    cranio::plugin::free_buffer,
    &kApi,
};

}  // namespace

extern "C" CRANIO_PLUGIN_EXPORT const CranioPluginDescriptor* cranio_plugin_entry(void) {
  return &kDescriptor;
}
