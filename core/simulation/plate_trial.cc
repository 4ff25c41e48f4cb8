#include "simulation/plate_trial.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "simulation/bone_dexels.h"
#include "simulation/compliance.h"

namespace cranio::simulation {
namespace {

// Diploë density varies with depth: a random smooth profile plus thin dense struts, the
// heterogeneity that makes a threshold detector fire early.
class PlateDensity : public DensityField {
 public:
  PlateDensity(std::mt19937_64& rng, double diploe_mean, double z_top, double z_bottom)
      : mean_(diploe_mean) {
    std::uniform_real_distribution<double> u(0, 1);
    for (auto& w : waves_) w = {0.15 * u(rng), 0.8 + 3.0 * u(rng), 2 * M_PI * u(rng)};
    const int struts = static_cast<int>(u(rng) * 3);
    for (int i = 0; i < struts; ++i)
      struts_.push_back(z_bottom + (z_top - z_bottom) * (0.2 + 0.6 * u(rng)));
  }
  double uniform_g_cm3(Layer layer) const override {
    if (layer == Layer::kOuterCortical) return 1.9;  // outer table denser [C Peterson 2002]
    if (layer == Layer::kInnerCortical) return 1.8;
    return std::numeric_limits<double>::quiet_NaN();
  }
  double at(const Eigen::Vector3d& p, Layer layer) const override {
    // The tables' constants live in uniform_g_cm3 alone, so removal's shortcut is this.
    if (const double u = uniform_g_cm3(layer); !std::isnan(u)) return u;
    double rho = mean_;
    for (const auto& w : waves_) rho *= 1 + w[0] * std::sin(w[1] * p.z() + w[2]);
    for (double z : struts_)
      if (std::abs(p.z() - z) < 0.15) rho = std::max(rho, 1.5);
    return rho;
  }

 private:
  double mean_;
  std::array<std::array<double, 3>, 3> waves_{};
  std::vector<double> struts_;
};

}  // namespace

recording::Recording simulate_plate_trial(const PlateTrialParams& p, PlateTruth* truth_out) {
  std::mt19937_64 rng(p.seed);
  std::uniform_real_distribution<double> u(0, 1);
  // Ranges: tables around the CT medians (2.4 / 1.7 mm), diploë 0.5–4 mm [C, docs/simulator.md].
  const double t_outer = p.outer_table_mm.value_or(1.6 + 1.6 * u(rng));
  const double t_diploe = p.diploe_mm.value_or(0.8 + 3.2 * u(rng));
  const double t_inner = p.inner_table_mm.value_or(1.0 + 1.4 * u(rng));
  const double feed = p.feed_mm_s.value_or(0.5 + 1.5 * u(rng));
  CutterParams cutter;
  cutter.spindle_rpm = p.spindle_rpm.value_or(30000 + 30000 * u(rng));
  const double diploe_rho = p.diploe_density_g_cm3.value_or(0.35 + 0.6 * u(rng));
  // Its own stream, so the draws above (and every existing dataset) stay as they were.
  std::mt19937_64 plan_rng(p.seed ^ 0x5eed0f9a7ULL);
  const double start_above = p.start_above_mm.value_or(0.5 + 1.5 * u(plan_rng));
  const double plan_error = p.plan_thickness_error.value_or(-0.15 + 0.3 * u(plan_rng));
  const float z_out = 0, z_ot = static_cast<float>(-t_outer);
  const float z_it = static_cast<float>(-t_outer - t_diploe);
  const float z_in = static_cast<float>(-t_outer - t_diploe - t_inner);
  DexelGridSpec grid;
  grid.origin_mm = Eigen::Vector3d::Zero();
  grid.a = Eigen::Vector3d::UnitX();
  grid.b = Eigen::Vector3d::UnitY();
  grid.c = Eigen::Vector3d::UnitZ();
  grid.half_width_mm = 2.6;
  grid.spacing_mm = 0.1;  // sideways; depth along each line is exact (see bone_dexels.h)
  BoneDexels bone(grid, [&](const Eigen::Vector3d&) {
    return Column{z_out, z_ot, z_it, z_in, true};
  });
  PlateDensity density(rng, diploe_rho, z_ot, z_it);
  ForceSensor sensor(cutter, p.noise, p.force_rate_hz, rng());
  std::vector<float> background;
  if (!p.background_wav.empty()) background = load_wav_mono(p.background_wav, p.sound.rate_hz);
  SoundSynth synth(p.sound, cutter, rng(), std::move(background));

  recording::Recording rec;
  rec.metadata = {{"force_rate_hz", p.force_rate_hz},
                  {"audio_rate_hz", p.sound.rate_hz},
                  {"source", "sim"},
                  {"trial", "plate"},
                  {"seed", p.seed},
                  {"labels", "truth"},
                  {"spindle_rpm", cutter.spindle_rpm},
                  {"feed_mm_s", feed},
                  {"layers_mm", {t_outer, t_diploe, t_inner}},
                  {"diploe_density_g_cm3", diploe_rho},
                  {"stiffness_n_per_mm", p.stiffness_n_per_mm},
                  {"units", {{"force", "N"}, {"torque", "N*mm"}, {"length", "mm"}}}};
  const double dt = 1.0 / p.force_rate_hz;
  const int per_cycle = static_cast<int>(std::lround(p.force_rate_hz / 100.0));
  const double z_start = start_above, z_end = z_in - p.end_below_mm;
  const double planned_thickness = (t_outer + t_diploe + t_inner) * (1 + plan_error);
  const double z_end_planned = -planned_thickness - p.end_below_mm;
  const double dwell_s = 0.3;  // keep recording after the stop: the idle-spindle spectrum
  // TCP frame for a straight-down cut: X = +x, tool axis Y = −z (into the plate), Z = +y.
  const Eigen::Quaterniond q_tcp(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()));
  PlateTruth truth;
  truth.thickness_mm = t_outer + t_diploe + t_inner;
  truth.planned_thickness_mm = planned_thickness;
  double commanded = z_start, stopped_at = -1;
  BurstDetector bursts(dt);
  double tip = z_start;
  AxialCompliance compliance(p.stiffness_n_per_mm, p.compliance_time_constant_s, dt);
  double deepest_tip = z_start, cycle_force = 0;
  bool cycle_burst = false;
  uint64_t audio_written = 0;
  std::vector<float> audio(static_cast<size_t>(p.sound.rate_hz / 100.0) + 2);
  for (int step = 0;; ++step) {
    const double t = step * dt;
    if (commanded > z_end)
      commanded = std::max(z_end, commanded - feed * dt);
    else if (stopped_at < 0)
      stopped_at = t;
    const double advance_mm = compliance.step(tip - commanded);  // z up, the tool goes down
    const double deflection = compliance.deflection_mm();
    tip = commanded + deflection;
    deepest_tip = std::min(deepest_tip, tip);
    const bool was_exposed = bone.dura_exposed();
    const Engagement e =
        bone.remove_ball({0, 0, tip + cutter.radius_mm}, cutter.radius_mm, density);
    const double r_eff = std::min(cutter.radius_mm, std::sqrt(e.contact_area_mm2 / M_PI));
    // Chip thickness follows how fast the tip really advances (the lagging tip, or the tip
    // creeping down as the deflection relaxes after a stop), not the commanded feed.
    const double tip_speed_mm_s = std::max(0.05, advance_mm / dt);
    const double f =
        cutting_force_n(cutter, e.removed_mm3, dt, tip_speed_mm_s, e.mean_density_g_cm3, r_eff);
    const double force_axial = cutter.thrust_ratio * f;
    compliance.observe(force_axial, advance_mm, e.removed_mm3 > 0);
    // On the tool: thrust back along −Y, and a small side force from uneven engagement.
    const Eigen::Vector3d f_tcp(0.2 * cutter.feed_ratio * f, -force_axial,
                                0.1 * cutter.feed_ratio * f);
    std::array<double, 6> w;
    sensor.sample(f_tcp, t, 1, &w);
    uint8_t label = 0;
    if (bone.dura_exposed())
      label = 4;
    else if (e.removed_mm3 > 1e-9)
      label = tip >= z_ot ? 1 : tip >= z_it ? 2 : 3;
    rec.wrench.push_back(w);
    rec.labels.push_back(label);
    if (!was_exposed && bone.dura_exposed()) {
      truth.breakthrough_time_s = t;
      truth.overshoot_mm = deflection;  // released when the plate gives way
      rec.events.push_back(
          {t,
           "breakthrough",
           {{"tip_mm", tip}, {"commanded_mm", commanded}, {"released_deflection_mm", deflection}}});
    }
    if (e.removed_mm3 > 0 && bursts.update(e.mean_density_g_cm3, label == 2)) cycle_burst = true;
    cycle_force += f;
    if ((step + 1) % per_cycle == 0) {
      const int cycle = (step + 1) / per_cycle;
      const uint64_t due = static_cast<uint64_t>(std::llround(cycle * p.sound.rate_hz / 100.0));
      const int n = static_cast<int>(due - audio_written);
      StepAcoustics acoustics;
      acoustics.force_n = cycle_force / per_cycle;
      // The thinning plate rings until it is broken through; then only the rim is cut.
      acoustics.remaining_mm =
          bone.dura_exposed() ? 1e9 : bone.remaining_mm(Eigen::Vector3d::Zero());
      acoustics.burst = cycle_burst;
      synth.synthesize(acoustics, n, audio.data());
      rec.audio.insert(rec.audio.end(), audio.begin(), audio.begin() + n);
      audio_written = due;
      recording::CycleRecord c;
      c.time_s = t;
      c.tcp_measured = {0, 0, tip, q_tcp.w(), q_tcp.x(), q_tcp.y(), q_tcp.z()};
      c.tcp_commanded = {0, 0, commanded, q_tcp.w(), q_tcp.x(), q_tcp.y(), q_tcp.z()};
      c.feed_mm_s = stopped_at < 0 ? feed : 0;
      c.progress = std::clamp((z_start - commanded) / (z_start - z_end_planned), 0.0, 1.0);
      c.phase = stopped_at < 0 ? 1 : 4;
      c.state = -1;
      rec.cycles.push_back(c);
      cycle_force = 0;
      cycle_burst = false;
      if (stopped_at >= 0 && t - stopped_at >= dwell_s) break;
    }
  }
  truth.duration_s = rec.cycles.empty() ? 0 : rec.cycles.back().time_s;
  rec.metadata["truth"] = {{"thickness_mm", truth.thickness_mm},
                           {"planned_thickness_mm", truth.planned_thickness_mm},
                           {"start_above_mm", start_above},
                           {"breakthrough_time_s", truth.breakthrough_time_s},
                           {"released_deflection_mm", truth.overshoot_mm},
                           {"penetration_mm", z_in - deepest_tip},
                           {"duration_s", truth.duration_s}};
  if (truth_out) *truth_out = truth;
  return rec;
}

}  // namespace cranio::simulation
