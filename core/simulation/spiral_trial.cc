#include "simulation/spiral_trial.h"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "perception/tone_meter.h"
#include "planning/planner.h"
#include "robot/cell_layout.h"
#include "robot/inverse_kinematics.h"

namespace cranio::simulation {
namespace {

// What a control loop hands the executor each cycle: the mean |F| and the sound RMS.
double mean_force_n(const CellFeedback& fb) {
  double sum = 0;
  for (int k = 0; k < fb.wrench_count; ++k) {
    const auto& w = fb.wrench[static_cast<size_t>(k)];
    sum += std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  }
  return fb.wrench_count ? sum / fb.wrench_count : 0;
}

double rms(const std::vector<float>& audio) {
  double sq = 0;
  for (float a : audio) sq += double(a) * a;
  return audio.empty() ? 0 : std::sqrt(sq / double(audio.size()));
}

}  // namespace

const char* regime_name(Regime r) {
  switch (r) {
    case Regime::kApproach:
      return "approach";
    case Regime::kMain:
      return "T_main";
    case Regime::kSearch:
      return "search passes";
    case Regime::kTMod:
      return "T_mod";
    case Regime::kCompletion:
      return "completion passes";
    case Regime::kRetract:
      return "retract";
  }
  return "?";
}

recording::Recording simulate_spiral_trial(const SpiralTrialParams& sp, SpiralTruth* truth_out) {
  std::mt19937_64 rng(sp.seed);
  std::uniform_real_distribution<double> u(0, 1);
  SimCellParams p;
  p.seed = sp.seed;
  p.skull.seed = sp.seed;
  p.reference_path = sp.reference_sim;
  planning::PlanRequest req;
  req.radius_mm = sp.radius_mm;
  req.depth_per_turn_mm = sp.depth_per_turn_mm;
  req.feed_mm_s = sp.v_set_mm_s;
  req.ball_clearance = sp.ball_clearance;
  WindowChoice window;
  std::shared_ptr<const TrialSkull> skull = sp.skull;
  if (!skull) {
    // The ellipsoid as before: a random direction within max_tilt of the vertex.
    const phantom::PhantomSkull phantom(p.skull);
    const double tilt = sp.max_tilt_from_vertex_deg * M_PI / 180 * std::sqrt(u(rng));
    const double azimuth = 2 * M_PI * u(rng);
    const Eigen::Vector3d dir(std::sin(tilt) * std::cos(azimuth),
                              std::sin(tilt) * std::sin(azimuth), std::cos(tilt));
    window.centre_mm = phantom.outer_point_mm(dir);
    window.axis = dir;
    window.region = "vertex";
  } else {
    window = skull->draw_window(sp.radius_mm, sp.seed);
    if (skull->kind() == "phantom") {
      p.skull = skull->phantom_params();
    } else {
      p.ct = skull->ct();
      p.ct_params = skull->ct_params();
      if (!sp.scan_truth) p.anatomical = skull->anatomical();  // its bone; the scan its density
    }
  }
  // The plan is made on the skull as the CT showed it; the truth then differs by the bias.
  req.center_mm = window.centre_mm;
  const auto plan = skull ? planning::plan(skull->mesh(), req)
                          : planning::plan(phantom::PhantomSkull(p.skull).mesh(), req);
  p.skull.thickness_bias_mm = sp.truth_thickness_bias_mm;

  std::ifstream in(sp.urdf);
  if (!in) throw std::runtime_error("spiral trial: cannot read " + sp.urdf.string());
  std::ostringstream urdf;
  urdf << in.rdbuf();
  auto chain = robot::KinematicChain::from_urdf(urdf.str(), "link_0", "link_ee");
  p.T_flange_tcp = robot::spindle_tool(150);
  chain.set_tool(p.T_flange_tcp);
  p.window_center_model_mm = plan.origin_mm;
  p.window_axis_model = plan.n;
  // Room for the groove's residual band (SimCell::kGrooveBandMm) round the planned circle.
  p.window_half_width_mm = sp.radius_mm + SimCell::kGrooveBandMm + 1;
  // The window faces up, 220 mm above the robot's base plane, 550 mm in front of it.
  const Eigen::Isometry3d T =
      robot::window_up_pose(plan.origin_mm, plan.n, Eigen::Vector3d(550, 0, 220));
  p.T_base_model = T;
  p.T_model_true = sp.T_model_true;
  p.skull_shift_mm = sp.skull_shift_mm;
  p.skull_shift_at_s = sp.skull_shift_at_s;
  if (!sp.background_wav.empty()) p.background = load_wav_mono(sp.background_wav, p.sound.rate_hz);

  // T_main and T_aux in the base frame (the executor plugins get them in the model frame and
  // T_base_model; here the trial maps them itself).
  auto to_base = [&](const std::vector<planning::Waypoint>& w) {
    std::vector<execution::PathPoint> pts;
    for (const auto& x : w) {
      pts.push_back({T * x.position_mm,
                     Eigen::Quaterniond(T.linear() * x.orientation.toRotationMatrix()), 0,
                     x.progress});
      pts.back().clearance_mm = x.clearance_mm;
    }
    return execution::Path(std::move(pts));
  };
  execution::ClosedLoopExecutor executor(sp.strategy);
  // from_json applies the parameters' rules (a smaller search depth takes the completion cap
  // down with it); the rest are the trial's own draws.
  nlohmann::json given =
      sp.executor_params.is_object() ? sp.executor_params : nlohmann::json::object();
  if (sp.extra_depth_mm) given["extra_depth_mm"] = *sp.extra_depth_mm;
  execution::ExecutorParams ep = execution::ExecutorParams::from_json(given);
  ep.v_set_mm_s = sp.v_set_mm_s;
  ep.v_safe_mm_s = sp.v_safe_mm_s;
  ep.xi_safe = sp.xi_safe;
  ep.sensed_completion = sp.sensed_completion ? 1 : 0;
  executor.load(to_base(plan.main_path), to_base(plan.aux_path), T.linear() * plan.n, ep);
  if (sp.strategy != execution::Strategy::kOpenLoop && !sp.perception)
    throw std::invalid_argument("spiral trial: a closed-loop executor needs a perception callback");

  // Start 10 mm above the first waypoint, along the window axis.
  Eigen::Isometry3d start = to_base(plan.main_path).pose_at(0);
  start.translation() += 10 * Eigen::Vector3d::UnitZ();
  const auto ik = robot::solve_ik(chain, start, robot::ready_pose());
  if (!ik.converged) throw std::runtime_error("spiral trial: the robot cannot reach the window");
  SimCell cell(chain, p, ik.q);

  recording::Recording rec;
  rec.metadata = {{"force_rate_hz", 1000},
                  {"audio_rate_hz", p.sound.rate_hz},
                  {"source", "sim"},
                  {"trial", "spiral"},
                  {"seed", sp.seed},
                  {"labels", "truth"},
                  {"label_kind", sp.local_labels ? "local" : "global"},
                  {"spindle_rpm", p.cutter.spindle_rpm},
                  {"radius_mm", sp.radius_mm},
                  {"depth_per_turn_mm", sp.depth_per_turn_mm},
                  {"n_turns", plan.n_turns},
                  {"v_set_mm_s", sp.v_set_mm_s},
                  {"v_safe_mm_s", sp.v_safe_mm_s},
                  {"xi_safe", sp.xi_safe},
                  {"executor", execution::to_string(sp.strategy)}};
  std::vector<float> audio;
  audio.reserve(512);
  CellFeedback fb;
  fb.audio = &audio;
  auto record = [&](const Eigen::Isometry3d& target, double feed, double xi, int phase) {
    cell.cycle(target, true, &fb);
    for (int k = 0; k < fb.wrench_count; ++k) {
      rec.wrench.push_back(fb.wrench[static_cast<size_t>(k)]);
      rec.labels.push_back(sp.local_labels ? fb.local_label : fb.truth_label);
    }
    rec.audio.insert(rec.audio.end(), audio.begin(), audio.end());
    recording::CycleRecord c;
    c.time_s = fb.time_s;
    const Eigen::Quaterniond qm(fb.T_base_tcp.linear()), qc(target.linear());
    const Eigen::Vector3d pm = fb.T_base_tcp.translation(), pc = target.translation();
    c.tcp_measured = {pm.x(), pm.y(), pm.z(), qm.w(), qm.x(), qm.y(), qm.z()};
    c.tcp_commanded = {pc.x(), pc.y(), pc.z(), qc.w(), qc.x(), qc.y(), qc.z()};
    c.feed_mm_s = feed;
    c.progress = xi;
    for (int i = 0; i < 7; ++i) c.joints_rad[static_cast<size_t>(i)] = fb.q[i];
    c.phase = phase;
    c.state = -1;
    rec.cycles.push_back(c);
  };
  // One cycle holding 10 mm above T_main's start; the executor then approaches (in air, where
  // it learns the force and sound levels of the idle spindle) and follows at v_set / v_safe.
  record(start, 0, 0, 0);
  bool broke = false;
  double detected_s = -1;
  execution::ExecutorOutput out;
  SpiralTruth t;
  // At most twice the planned time plus a minute: a stuck executor ends the trial, not the run.
  // The passes after T_main may add one loop at v_safe per search step (extra_depth / step) and
  // per completion pass: room for them, then the trial ends (finished = false says so).
  const double loop_s = 2 * M_PI * sp.radius_mm / sp.v_safe_mm_s;
  const int search_loops = static_cast<int>(std::ceil(ep.extra_depth_mm / ep.extra_step_mm)) + 1;
  const int max_cycles = static_cast<int>(
      (2 * plan.expected_time_s + (ep.max_passes + search_loops) * loop_s + 60) / SimCell::kCycleS);
  for (int k = 0; k < max_cycles && out.phase != execution::Phase::kDone; ++k) {
    execution::ExecutorInput x;
    x.dt_s = SimCell::kCycleS;
    x.T_base_tcp = fb.T_base_tcp;
    x.force_n = mean_force_n(fb);
    x.sound_rms = rms(audio);
    const auto tones = perception::ring_tones(audio.data(), audio.size(), p.sound.rate_hz,
                                              p.cutter.spindle_rpm, p.sound.resonance_harmonic);
    x.ring_amplitude = tones.ring_amplitude;
    x.ring_reference_amplitude = tones.reference_amplitude;
    if (sp.perception && sp.strategy != execution::Strategy::kOpenLoop) {
      CycleSensing cs;
      cs.wrench = fb.wrench.data();
      cs.wrench_count = fb.wrench_count;
      cs.audio = &audio;
      cs.progress = out.xi;
      cs.T_base_tcp = fb.T_base_tcp;
      cs.truth_label = fb.truth_label;
      cs.tip_through = fb.tip_through;
      cs.rearm = out.rearm_perception;
      const PerceptionReading r = sp.perception(cs);
      // For a replay: the state recorded with this cycle comes from the re-armed filter.
      if (r.rearmed)
        rec.events.push_back({fb.time_s, "perception_rearmed", {{"cycle", rec.cycles.size()}}});
      x.perception_state = r.state;
      x.through_p = r.through_p;
    }
    // The regime of this cycle, from what the executor did last cycle (its input's time).
    const Regime regime = out.phase == execution::Phase::kIdle       ? Regime::kApproach
                          : out.phase == execution::Phase::kMain     ? Regime::kMain
                          : out.phase != execution::Phase::kResidual ? Regime::kRetract
                          : !out.breakthrough                        ? Regime::kSearch
                          : out.pass <= 1                            ? Regime::kTMod
                                                                     : Regime::kCompletion;
    if (x.perception_state) {
      const bool says = execution::says_through(x, ep.through_threshold);
      auto& c = t.regimes[size_t(regime)];
      ++c.cycles;
      c.through_cycles += fb.tip_through;
      c.false_alarms += says && !fb.tip_through;
      c.missed += !says && fb.tip_through;
    }
    const int pass_before = out.pass;
    const int refused_before = out.refused_calls;
    executor.step(x, &out);
    if (out.refused_calls != refused_before)
      rec.events.push_back({fb.time_s, "breakthrough_refused", {{"xi", out.xi}}});
    if (out.pass != pass_before && out.phase == execution::Phase::kResidual)
      rec.events.push_back({fb.time_s,
                            "pass",
                            {{"pass", out.pass},
                             {"after_breakthrough", out.breakthrough},
                             {"arc_offset_max_mm", out.arc_offset_max_mm}}});
    if (out.breakthrough && detected_s < 0) {
      detected_s = fb.time_s;
      t.detected_xi = out.xi;
      t.detected_delta_n_mm = out.delta_mm.dot(T.linear() * plan.n);
      t.detected_bone_below_mm = fb.bone_below_tip_mm;
      t.detected_label = fb.local_label;
      rec.events.push_back(
          {fb.time_s,
           "breakthrough_detected",
           {{"xi", out.xi}, {"delta_mm", {out.delta_mm.x(), out.delta_mm.y(), out.delta_mm.z()}}}});
    }
    record(out.T_base_target, out.feed_mm_s, out.xi, static_cast<int>(out.phase));
    rec.cycles.back().state = x.perception_state.value_or(-1);
    if (t.tip_through_time_s < 0 && fb.tip_through) t.tip_through_time_s = fb.time_s;
    if (t.injury_time_s < 0 && cell.dural_injury()) {
      t.injury_time_s = fb.time_s;
      t.injury_regime = regime;
      t.injury_pass = out.pass;
      t.injury_arc_offset_mm = out.arc_offset_max_mm;
      t.injury_bone_below_mm = fb.bone_below_tip_mm;
      t.injury_ring = out.ring;
      rec.events.push_back({fb.time_s,
                            "dural_injury",
                            {{"regime", regime_name(regime)},
                             {"pass", out.pass},
                             {"arc_offset_max_mm", out.arc_offset_max_mm}}});
    }
    if (!broke && cell.dura_exposed()) {
      broke = true;
      rec.events.push_back({cell.breakthrough_time_s(), "breakthrough", {{"xi", out.xi}}});
    }
  }
  const auto contour = cell.contour_truth(sp.radius_mm);
  t.residual_mean_mm = contour.mean_mm;
  t.residual_max_mm = contour.max_mm;
  t.residual_planned_circle_max_mm = contour.planned_circle_max_mm;
  t.residual_profile_mm = contour.residual_mm;
  t.breakthrough_time_s = cell.breakthrough_time_s();
  t.max_penetration_mm = cell.max_penetration_mm();
  t.overshoot_mm = cell.overshoot_mm();
  t.dura_exposed = cell.dura_exposed();
  t.flap_free = contour.flap_free;
  t.duration_s = cell.time_s();
  t.finished = out.phase == execution::Phase::kDone;
  t.detected_time_s = detected_s;
  t.refused_calls = out.refused_calls;
  t.delta_mm = out.delta_mm;
  t.dural_injury = cell.dural_injury();
  t.skull = skull ? skull->name() : "phantom-" + std::to_string(sp.seed);
  t.region = window.region;
  t.truth_source = p.anatomical ? "anatomy" : p.ct ? "ct" : "phantom";
  t.window_centre_mm = window.centre_mm;
  rec.metadata["truth"] = {{"breakthrough_time_s", t.breakthrough_time_s},
                           {"max_penetration_mm", t.max_penetration_mm},
                           {"overshoot_mm", t.overshoot_mm},
                           {"dura_exposed", t.dura_exposed},
                           {"dural_injury", cell.dural_injury()},
                           {"residual_mean_mm", t.residual_mean_mm},
                           {"residual_max_mm", t.residual_max_mm},
                           {"residual_planned_circle_max_mm", t.residual_planned_circle_max_mm},
                           {"flap_free", t.flap_free},
                           {"skull", t.skull},
                           {"region", t.region},
                           {"truth_source", t.truth_source},
                           {"duration_s", t.duration_s},
                           {"finished", t.finished},
                           {"detected_time_s", t.detected_time_s},
                           {"refused_calls", t.refused_calls},
                           {"delta_mm", {t.delta_mm.x(), t.delta_mm.y(), t.delta_mm.z()}}};
  if (truth_out) *truth_out = t;
  return rec;
}

}  // namespace cranio::simulation
