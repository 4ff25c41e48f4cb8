// A spiral craniotomy on a phantom in simulation: plan the window with the paper's planner,
// then run one of the executors of core/execution (open loop by default: T_main at v_set /
// v_safe and T_aux, the paper's failing baseline and the training data for a detector; or
// Algorithm 2 / stop, with a perception callback) with the plant's perturbations.
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "execution/executor.h"

#include "recording/recording.h"
#include "simulation/sim_cell.h"
#include "simulation/trial_skull.h"

namespace cranio::simulation {

// What perception sees each cycle (the frame the perception ABI hands a plugin).
struct CycleSensing {
  const std::array<double, 6>* wrench = nullptr;
  int wrench_count = 0;
  const std::vector<float>* audio = nullptr;
  double progress = 0;
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();
  uint8_t truth_label = 0;   // for oracle perception in experiments only
  bool tip_through = false;  // … and the local truth behind it (CellFeedback::tip_through)
  // The executor refused perception's lock last cycle: release it before this step
  // (ExecutorOutput::rearm_perception).
  bool rearm = false;
};
// What perception says each cycle: s_t, and (optionally) its own unfiltered evidence that the
// tip is past the bone (ExecutorInput::through_p). An int converts: a state alone.
struct PerceptionReading {
  PerceptionReading(int s = 0) : state(s) {}  // NOLINT: implicit on purpose
  PerceptionReading(int s, double p) : state(s), through_p(p) {}
  int state;
  std::optional<double> through_p;
  bool rearmed = false;  // it released its lock as CycleSensing::rearm asked (an oracle does not)
};
using PerceptionFn = std::function<PerceptionReading(const CycleSensing&)>;

struct SpiralTrialParams {
  uint64_t seed = 1;
  double radius_mm = 10;
  double depth_per_turn_mm = 0.5;
  double v_set_mm_s = 2.0, v_safe_mm_s = 1.0, xi_safe = 0.9;  // [C] the seed paper
  bool sensed_completion = false;  // the executor's completion by sensing (executor.h)
  // Record CellFeedback::local_label instead of the global truth label (DAgger data for a
  // network whose O_t[4] is the per-arc through-signal; metadata.label_kind says which).
  bool local_labels = false;
  // An anatomical skull's bone is its anatomy (SimCellParams::anatomical), its CT only the
  // density; true: its CT's columns are the bone too, as before 2026-12-24 (the scan's 0.8 mm
  // staircase then is the dura's shape).
  bool scan_truth = false;
  std::optional<double> extra_depth_mm;  // the executor's, when not its default
  // The plan keeps the ball above the planned inner surface (PlanRequest::ball_clearance);
  // false: the paper's tip on the inner contour.
  bool ball_clearance = true;
  // Any other executor parameters (ExecutorParams::from_json keys), applied before the trial's
  // own draws (feeds, ξ_safe, sensed_completion); a bad key is refused with its name.
  nlohmann::json executor_params = nlohmann::json::object();
  execution::Strategy strategy = execution::Strategy::kOpenLoop;
  PerceptionFn perception;  // required unless open loop; called once per cycle after approach
  // Perturbations of the plant (SimCellParams): registration error [model ← true], a skull
  // shift ramped in at shift_at_s, and the truth skull's thickness bias against the plan.
  Eigen::Isometry3d T_model_true = Eigen::Isometry3d::Identity();
  Eigen::Vector3d skull_shift_mm = Eigen::Vector3d::Zero();
  double skull_shift_at_s = -1;
  double truth_thickness_bias_mm = 0;  // > 0: the real bone is thicker than the plan's CT
  // The skull planned and milled (trial_skull.h); null: the ellipsoid phantom of `seed`, its
  // window within max_tilt_from_vertex_deg of the vertex.
  std::shared_ptr<const TrialSkull> skull;
  double max_tilt_from_vertex_deg = 25;
  std::filesystem::path urdf;  // the iiwa description (required)
  std::filesystem::path background_wav;
  bool reference_sim = false;  // SimCellParams::reference_path (sim_bench's baseline)
};

// Where in the run a cycle was, for perception's per-regime error counts.
enum class Regime { kApproach = 0, kMain, kSearch, kTMod, kCompletion, kRetract };
constexpr int kRegimes = 6;
const char* regime_name(Regime r);
// Perception's own through-signal (through_p ≥ 0.5, or s_t == 4 without it) against the local
// truth (CellFeedback::tip_through) per cycle: a false alarm stops an arc (or the cut) early,
// a miss sends a through arc a step deeper.
struct RegimeCounts {
  long cycles = 0, false_alarms = 0, through_cycles = 0, missed = 0;
  RegimeCounts& operator+=(const RegimeCounts& o) {
    cycles += o.cycles;
    false_alarms += o.false_alarms;
    through_cycles += o.through_cycles;
    missed += o.missed;
    return *this;
  }
};

struct SpiralTruth {
  double breakthrough_time_s = -1, max_penetration_mm = 0, overshoot_mm = 0;
  double detected_time_s = -1;  // when the executor latched a breakthrough (−1: never)
  // When the ball's lowest point first went past the bone (CellFeedback::tip_through; −1:
  // never): the local breakthrough, which the dura's first exposure anywhere under the ball
  // (breakthrough_time_s) can precede by seconds where the underside slopes.
  double tip_through_time_s = -1;
  Eigen::Vector3d delta_mm = Eigen::Vector3d::Zero();
  // At the latch: ξ, δ along n̂ (> 0: the tip above T_aux), the bone left under the tip by the
  // truth (NaN: never latched, or off the bone) and the local truth label there.
  double detected_xi = -1, detected_delta_n_mm = 0;
  double detected_bone_below_mm = std::numeric_limits<double>::quiet_NaN();
  int detected_label = -1;
  int refused_calls = 0;  // locks the executor's gate refused (re-armed)
  bool dural_injury = false;
  // Where an injury happened: the cycle the penetration first passed the injury threshold,
  // its regime, the executor's pass and deepest arc offset, and the bone the truth saw under
  // the ball's lowest point then (NaN: off the bone). injury_time_s < 0: no injury.
  double injury_time_s = -1, injury_arc_offset_mm = 0;
  double injury_bone_below_mm = std::numeric_limits<double>::quiet_NaN();
  Regime injury_regime = Regime::kApproach;
  int injury_pass = 0;
  bool injury_ring = false;                          // the executor heard the ring that cycle
  double residual_mean_mm = 0, residual_max_mm = 0;  // under the groove (SimCell::ContourTruth)
  double residual_planned_circle_max_mm = 0;         // on the planned circle
  std::vector<double> residual_profile_mm;           // under the groove, every 1° (φ from 0)
  bool dura_exposed = false, flap_free = false;
  double duration_s = 0;
  bool finished = false;  // the executor retracted (false: the trial's time limit ended it)
  std::string skull, region, truth_source;  // what was milled, where
  Eigen::Vector3d window_centre_mm = Eigen::Vector3d::Zero();
  std::array<RegimeCounts, kRegimes> regimes{};
};

// Throws std::runtime_error if the plan or the robot's reach fails.
recording::Recording simulate_spiral_trial(const SpiralTrialParams& params,
                                           SpiralTruth* truth = nullptr);

}  // namespace cranio::simulation
