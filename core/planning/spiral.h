// The adaptive spiral of eqs. (2)–(3): T_main blends from the outer to the inner contour over
// N_turns = ⌈ΔH / P⌉ turns; T_aux is one more turn at α = 1 (on the inner contour).
#pragma once

#include "planning/contours.h"

namespace cranio::planning {

struct SpiralPoint {
  Eigen::Vector3d position_mm;
  double phi_rad;  // unwrapped: φ_start … φ_end (+2π for T_aux)
  double alpha;
  int turn;
};

struct Spiral {
  int n_turns = 0;
  double delta_h_mm = 0;
  double theta_total_rad = 0;
  std::vector<SpiralPoint> main_path, aux_path;  // dense: samples_per_turn points per turn
};

// Blend weight of eq. (2) for an unwrapped φ.
double blend_alpha(double phi_rad, double phi_start_rad, double theta_total_rad);

Spiral make_spiral(const Contours& contours, const CylinderFrame& frame, const PlanRequest& req);

}  // namespace cranio::planning
