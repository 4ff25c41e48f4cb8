// A spiral craniotomy on a phantom in simulation, open loop: plan the window with the paper's
// planner, then follow T_main (v_set, v_safe for ξ ≥ ξ_safe) and T_aux with no perception —
// the paper's failing baseline, and the training data for a detector that must stop it.
#pragma once

#include <filesystem>

#include "recording/recording.h"
#include "simulation/sim_cell.h"

namespace cranio::simulation {

struct SpiralTrialParams {
  uint64_t seed = 1;
  double radius_mm = 10;
  double depth_per_turn_mm = 0.5;
  double v_set_mm_s = 2.0, v_safe_mm_s = 1.0, xi_safe = 0.9;  // [C] the seed paper
  bool follow_aux = true;
  double max_tilt_from_vertex_deg = 25;  // window centre drawn within this of the vertex
  std::filesystem::path urdf;            // the iiwa description (required)
  std::filesystem::path background_wav;
};

struct SpiralTruth {
  double breakthrough_time_s = -1, max_penetration_mm = 0, overshoot_mm = 0;
  double residual_mean_mm = 0, residual_max_mm = 0;
  bool dura_exposed = false, flap_free = false;
  double duration_s = 0;
};

// Throws std::runtime_error if the plan or the robot's reach fails.
recording::Recording simulate_spiral_trial(const SpiralTrialParams& params,
                                           SpiralTruth* truth = nullptr);

}  // namespace cranio::simulation
