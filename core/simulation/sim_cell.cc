#include "simulation/sim_cell.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "planning/cylinder_frame.h"
#include "robot/inverse_kinematics.h"
#include "simulation/phantom_columns.h"
#include "util/fast_sin.h"

namespace cranio::simulation {
namespace {

// Bone density of the true skull: tables dense, diploë heterogeneous in 3-D, with a few thin
// dense trabecular plates (struts) roughly parallel to the surface: cutting one makes a burst
// in force and sound that fools a threshold detector.
class SkullDensity : public DensityField {
 public:
  SkullDensity(std::mt19937_64& rng, const Eigen::Vector3d& window_centre,
               const Eigen::Vector3d& axis, bool libm_sin)
      : libm_sin_(libm_sin) {
    std::uniform_real_distribution<double> u(0, 1);
    mean_ = 0.35 + 0.6 * u(rng);
    for (auto& w : waves_) {
      w.k = Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized() *
            (0.8 + 3.0 * u(rng));
      w.amplitude = 0.15 * u(rng);
      w.phase = 2 * M_PI * u(rng);
    }
    const int struts = static_cast<int>(u(rng) * 4);  // 0–3
    for (int i = 0; i < struts; ++i) {
      const Eigen::Vector3d tilt(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      const Eigen::Vector3d n = (axis + 0.2 * tilt).normalized();
      // Somewhere in a typical diploë: 2.5–6 mm below the outer surface [A].
      struts_.push_back({n, n.dot(window_centre - (2.5 + 3.5 * u(rng)) * axis)});
    }
  }
  double uniform_g_cm3(Layer layer) const override {
    if (layer == Layer::kOuterCortical) return 1.9;
    if (layer == Layer::kInnerCortical) return 1.8;
    return std::numeric_limits<double>::quiet_NaN();
  }
  double at(const Eigen::Vector3d& p, Layer layer) const override {
    // The tables' constants live in uniform_g_cm3 alone, so removal's shortcut is this.
    if (const double u = uniform_g_cm3(layer); !std::isnan(u)) return u;
    double rho = mean_;
    for (const auto& w : waves_) {
      const double arg = w.k.dot(p) + w.phase;
      rho *= 1 + w.amplitude * (libm_sin_ ? std::sin(arg) : util::fast_sin(arg));
    }
    for (const auto& s : struts_)
      if (std::abs(s.normal.dot(p) - s.offset) < 0.15) rho = std::max(rho, 1.5);
    return rho;
  }

 private:
  struct Wave {
    Eigen::Vector3d k;
    double amplitude, phase;
  };
  struct Strut {
    Eigen::Vector3d normal;
    double offset;
  };
  double mean_ = 0.6;
  std::array<Wave, 4> waves_{};
  std::vector<Strut> struts_;
  bool libm_sin_ = false;
};

// Density of a CT truth: from the CT value at the point.
class CtDensity : public DensityField {
 public:
  CtDensity(std::shared_ptr<const CtVolume> ct, const Eigen::Isometry3d& T_true_base)
      : ct_(std::move(ct)), T_true_base_(T_true_base) {}
  double at(const Eigen::Vector3d& p_base, Layer) const override {
    return density_from_hu(ct_->value_at(T_true_base_ * p_base));
  }

 private:
  std::shared_ptr<const CtVolume> ct_;
  Eigen::Isometry3d T_true_base_;
};

// A CT's or a mesh's thickness made wrong on purpose (the plan's model is not the patient): the
// inner surface moves along the line by the bias plus a smooth field of four plane waves of
// 15–60 mm wavelength (the scale of regional thickness change over a window).
class ThicknessError {
 public:
  ThicknessError(double bias_mm, double noise_mm, uint64_t seed)
      : bias_(bias_mm), noise_(noise_mm) {
    std::mt19937_64 rng(seed * 2654435761u + 17);
    std::uniform_real_distribution<double> u(0, 1);
    for (auto& w : waves_) {
      const Eigen::Vector3d d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      w.k = d.normalized() * (2 * M_PI / (15 + 45 * u(rng)));
      w.phase = 2 * M_PI * u(rng);
    }
  }
  bool active() const { return bias_ != 0 || noise_ != 0; }
  // Moves the inner surface (and inner table) of `col` deeper by the error at p; never leaves
  // less than 0.5 mm of bone.
  void apply(const Eigen::Vector3d& p, Column* col) const {
    if (!col->bone || !active()) return;
    double field = 0;
    for (const auto& w : waves_) field += std::sin(w.k.dot(p) + w.phase) / 2;  // ≈ ±1
    const double total = col->z_outer - col->z_inner;
    const double extra = std::max(bias_ + noise_ * field, 0.5 - total);
    const double it = col->z_inner_table - col->z_inner;
    col->z_inner = static_cast<float>(col->z_inner - extra);
    col->z_inner_table =
        static_cast<float>(std::min<double>(col->z_inner + it, col->z_outer_table));
  }

 private:
  struct Wave {
    Eigen::Vector3d k;
    double phase;
  };
  double bias_, noise_;
  std::array<Wave, 4> waves_{};
};

}  // namespace

SimCell::SimCell(const robot::KinematicChain& chain, const SimCellParams& params,
                 const robot::JointVector& q0)
    : chain_(chain),
      p_(params),
      skull_(params.skull),
      T_base_true_(params.T_base_model * params.T_model_true),
      sensor_(params.cutter, params.noise, 1.0 / (kCycleS / kSubsteps), params.seed * 7919 + 1),
      synth_(params.sound, params.cutter, params.seed * 104729 + 2, params.background),
      bursts_detector_(kCycleS / kSubsteps),
      compliance_(params.stiffness_n_per_mm, params.compliance_time_constant_s,
                  kCycleS / kSubsteps),
      q_cmd_(q0),
      q_meas_(q0) {
  if (q0.size() != chain.dof())
    throw std::invalid_argument("sim cell: q0 must have one value per joint");
  if (!(p_.servo_time_constant_s > 0) || !(p_.stiffness_n_per_mm > 0) ||
      !(p_.compliance_time_constant_s > 0))
    throw std::invalid_argument("sim cell: time constants and stiffness must be > 0");
  chain_.set_tool(p_.T_flange_tcp);
  std::mt19937_64 rng(p_.seed);
  density_ = std::make_unique<SkullDensity>(
      rng, T_base_true_ * p_.window_center_model_mm,
      T_base_true_.linear() * p_.window_axis_model.normalized(), p_.reference_path);
  // The dexel grid sits on the true skull's window, in the base frame.
  const Eigen::Vector3d centre = T_base_true_ * p_.window_center_model_mm;
  const Eigen::Vector3d axis = T_base_true_.linear() * p_.window_axis_model.normalized();
  const auto frame = planning::make_cylinder_frame(centre, axis, std::nullopt);
  if (!frame) throw std::invalid_argument("sim cell: window axis is degenerate");
  DexelGridSpec spec{
      centre, frame->u, frame->v, frame->n, p_.window_half_width_mm, p_.dexel_spacing_mm};
  const Eigen::Isometry3d T_true_base = T_base_true_.inverse();
  // The phantom carries its thickness error itself; a CT or a mesh gets it here.
  const ThicknessError error(p_.skull.thickness_bias_mm, p_.skull.extra_noise_mm,
                             p_.skull.extra_noise_seed);
  bone_ = std::make_unique<BoneDexels>(spec, [&](const Eigen::Vector3d& p_base) {
    const Eigen::Vector3d p = T_true_base * p_base, c = T_true_base.linear() * axis;
    if (!p_.ct && !p_.mesh && !p_.anatomical) return phantom_column(skull_, p, c);
    Column col = p_.anatomical ? anatomy_column(*p_.anatomical, p, c)
                 : p_.ct       ? p_.ct->column(p, c, p_.ct_params)
                               : p_.mesh->column(p, c);
    error.apply(p, &col);
    return col;
  });
  bone_->set_reference_path(p_.reference_path);
  if (p_.ct) density_ = std::make_unique<CtDensity>(p_.ct, T_true_base);
  last_tip_ = chain_.forward(q_meas_).translation();
}

std::vector<double> SimCell::residual_along_circle(double radius_mm, int samples) const {
  const auto& g = bone_->spec();
  std::vector<double> out;
  out.reserve(static_cast<size_t>(samples));
  for (int j = 0; j < samples; ++j) {
    const double phi = 2 * M_PI * j / samples;
    out.push_back(
        bone_->remaining_mm(g.origin_mm + radius_mm * (std::cos(phi) * g.a + std::sin(phi) * g.b)));
  }
  return out;
}

std::vector<double> SimCell::residual_under_groove(double radius_mm, double band_mm,
                                                   int samples) const {
  const auto& g = bone_->spec();
  std::vector<double> out;
  out.reserve(static_cast<size_t>(samples));
  // The band's inner edge stays at 2/3 of the radius: a hole in the flap is not the groove.
  const double r_lo = radius_mm - std::min(band_mm, radius_mm / 3),
               r_hi = std::min(g.half_width_mm, radius_mm + band_mm);
  for (int j = 0; j < samples; ++j) {
    const double phi = 2 * M_PI * j / samples;
    const Eigen::Vector3d dir = std::cos(phi) * g.a + std::sin(phi) * g.b;
    double least = std::numeric_limits<double>::infinity();
    for (double r = r_lo; r <= r_hi + 1e-9; r += 0.5 * g.spacing_mm) {
      const Eigen::Vector3d p = g.origin_mm + r * dir;
      // A line that never held bone (a foramen, the CT's edge) is no cut.
      if (bone_->original_thickness_mm(p) > 0) least = std::min(least, bone_->remaining_mm(p));
    }
    out.push_back(std::isfinite(least) ? least : 0.0);
  }
  return out;
}

SimCell::ContourTruth SimCell::contour_truth(double radius_mm) const {
  ContourTruth t;
  for (double r : residual_along_circle(radius_mm, 72))
    t.planned_circle_max_mm = std::max(t.planned_circle_max_mm, r);
  t.residual_mm = residual_under_groove(radius_mm, kGrooveBandMm, 360);
  for (double r : t.residual_mm) {
    t.mean_mm += r / static_cast<double>(t.residual_mm.size());
    t.max_mm = std::max(t.max_mm, r);
  }
  t.flap_free = t.max_mm <= kFreeFlapResidualMm;
  return t;
}

Eigen::Vector3d SimCell::skull_shift_at(double t_s) const {
  if (p_.skull_shift_at_s < 0 || t_s < p_.skull_shift_at_s) return Eigen::Vector3d::Zero();
  const double w = p_.skull_shift_ramp_s > 0
                       ? std::min(1.0, (t_s - p_.skull_shift_at_s) / p_.skull_shift_ramp_s)
                       : 1.0;
  return w * p_.skull_shift_mm;
}

void SimCell::cycle(const std::optional<Eigen::Isometry3d>& T_base_target, bool spindle_on,
                    CellFeedback* out) {
  if (T_base_target) q_cmd_ = robot::ik_step(chain_, q_cmd_, *T_base_target, kCycleS);
  const double dt = kCycleS / kSubsteps;
  const double servo = 1.0 - std::exp(-dt / p_.servo_time_constant_s);
  const double r = p_.cutter.radius_mm;
  double force_sum = 0;
  uint8_t label = 0;
  bool burst = false, tip_through = false;
  double bone_below_tip_mm = std::numeric_limits<double>::quiet_NaN();
  uint8_t local_label = 0;
  const Eigen::Vector3d cycle_start_tip = last_tip_;
  Eigen::Vector3d lowest_in_skull = last_tip_;  // the ball's lowest point, skull frame
  for (int s = 0; s < kSubsteps; ++s) {
    const double t = time_s_ + s * dt;
    q_meas_ += servo * (q_cmd_ - q_meas_);
    const Eigen::Isometry3d T = chain_.forward(q_meas_);
    const Eigen::Vector3d y = T.linear().col(1);  // tool axis, into the bone
    const double advance = compliance_.step((T.translation() - last_tip_).dot(y));
    const Eigen::Vector3d tip = T.translation() - compliance_.deflection_mm() * y;
    Engagement e;
    // The skull may have moved: cut where the tool is relative to the bone.
    const Eigen::Vector3d tip_in_skull = tip - skull_shift_at(t);
    if (spindle_on) e = bone_->remove_ball(tip_in_skull - r * y, r, *density_);
    const Eigen::Vector3d motion = tip - last_tip_;
    const double speed = std::max(0.05, motion.norm() / dt);
    const double r_eff = std::min(r, std::sqrt(e.contact_area_mm2 / M_PI));
    const double f =
        cutting_force_n(p_.cutter, e.removed_mm3, dt, speed, e.mean_density_g_cm3, r_eff);
    const double thrust = p_.cutter.thrust_ratio * f;
    compliance_.observe(thrust, advance, e.removed_mm3 > 0);
    // On the tool, in the TCP frame: thrust back along −Y, and resistance against the
    // sideways motion.
    Eigen::Vector3d lateral = motion - motion.dot(y) * y;
    lateral = lateral.norm() > 1e-9 ? lateral.normalized() : Eigen::Vector3d::Zero();
    const Eigen::Vector3d f_base = -thrust * y - p_.cutter.feed_ratio * f * lateral;
    const Eigen::Vector3d f_tcp = T.linear().transpose() * f_base;
    sensor_.sample(f_tcp, t, 1, &out->wrench[static_cast<size_t>(s)]);
    force_sum += f;
    if (bone_->dura_exposed()) {
      if (breakthrough_time_s_ < 0) {
        breakthrough_time_s_ = t;
        overshoot_open_ = true;
      }
      if (overshoot_open_) overshoot_mm_ = std::max(overshoot_mm_, e.max_penetration_mm);
      label = 4;
    } else if (e.removed_mm3 > 1e-9) {
      label = static_cast<uint8_t>(bone_->original_layer_at(tip_in_skull));
      // A density jump in the diploë (a strut): a short broadband burst in the sound.
      if (bursts_detector_.update(e.mean_density_g_cm3, label == 2)) burst = true;
      if (label == 0) label = 1;  // cutting at the outer surface itself
    }
    last_tip_ = tip;
    const auto& spec = bone_->spec();
    const Eigen::Vector3d lowest = tip_in_skull - r * y - r * spec.c;
    lowest_in_skull = lowest;
    const Column* col = bone_->column(lowest);
    tip_through = col && col->bone && (lowest - spec.origin_mm).dot(spec.c) < col->z_inner;
    bone_below_tip_mm = col && col->bone ? (lowest - spec.origin_mm).dot(spec.c) - col->z_inner
                                         : std::numeric_limits<double>::quiet_NaN();
    // As sticky within the cycle as the label: the last substep that said something.
    if (tip_through)
      local_label = 4;
    else if (e.removed_mm3 > 1e-9)
      local_label = static_cast<uint8_t>(
          std::max(1, static_cast<int>(bone_->original_layer_at(tip_in_skull))));
    else if (local_label == 4)
      local_label = 0;  // out of the hole it went through, cutting nothing
    if (!bone_->dura_exposed()) local_label = label;  // the same as the global one till then
  }
  // Descent along the window axis this cycle; the overshoot window closes when it stops.
  const double descended = (cycle_start_tip - last_tip_).dot(bone_->spec().c);
  if (overshoot_open_ && descended <= 1e-6) overshoot_open_ = false;
  const uint64_t due =
      static_cast<uint64_t>(std::llround((cycles_ + 1) * p_.sound.rate_hz * kCycleS));
  const int n = static_cast<int>(due - audio_written_);
  if (out->audio) {
    out->audio->resize(static_cast<size_t>(n));  // no allocation once the caller reserved 512
    StepAcoustics a;
    a.force_n = force_sum / kSubsteps;
    // The thin-plate ring is the bone left under the ball's lowest point (in the skull's
    // frame, where the cut is): it grows as that bone thins and is gone where it is cut
    // through (nothing left under the cutter to ring). Until 2026-12-24 it stopped everywhere
    // at the first exposure — right for a plunge through a plate, not for a groove, whose
    // shell elsewhere on the contour is still bone under the cutter — and was read at the
    // tool's tip column in the cell's frame (off by the skull's shift and the tool's tilt,
    // which after an exposure is the difference between the groove's wall and its floor).
    const double under_mm = bone_->remaining_mm(lowest_in_skull);
    a.remaining_mm = under_mm > 0 ? under_mm : 1e9;
    a.spindle_on = spindle_on;
    a.burst = burst;
    if (burst) ++bursts_;
    synth_.synthesize(a, n, out->audio->data());
  }
  audio_written_ = due;
  ++cycles_;
  time_s_ += kCycleS;
  out->time_s = time_s_;
  out->q = q_meas_;
  out->T_base_tcp = chain_.forward(q_meas_);
  out->wrench_count = kSubsteps;
  out->truth_label = label;
  out->tip_through = tip_through;
  out->local_label = local_label;
  out->bone_below_tip_mm = bone_below_tip_mm;
}

}  // namespace cranio::simulation
