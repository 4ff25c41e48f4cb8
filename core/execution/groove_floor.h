// The groove's floor as T_main (and the search passes) left it: per angle around the window's
// axis, the deepest the ball's tip has been. T_mod is T_aux moved by one δ (Algorithm 2), and
// where T_main went deeper than that at other angles the ball of T_mod passes above the floor
// it already cut: it touches nothing, nothing rings, and completion by sensing reads the
// silence as "through" — a shell left under a floor nobody goes back to (890032: two arcs
// silent from T_mod's first pass over 0.6 mm of bone, 0.1–0.15 mm above T_main's floor, which
// had rung). The passes start those arcs at that floor, a step into what rang under it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>

#include "execution/contour_angle.h"

namespace cranio::execution {

class GrooveFloor {
 public:
  static constexpr int kBins = 72;  // 5° each: a fifth of the 24 arcs' width

  // Angles as `frame` gives them (the arcs'); forgets the floor.
  void reset(const ContourAngle& frame);
  // The tip was at p (measured, base frame), with remaining_mm of bone under it by the ring's
  // estimate (+inf: no ring): the floor at its angle is at least that deep.
  void reach(const Eigen::Vector3d& tip_mm,
             double remaining_mm = std::numeric_limits<double>::infinity());
  // How far p is above the deepest the tip has been at p's angle (≤ 0 where it was never
  // deeper, 0 where the angle was never reached).
  double above_mm(const Eigen::Vector3d& p_mm) const;
  // The smallest estimate of the bone under that floor heard within kAtFloorMm of it (+inf:
  // it never rang there).
  double bone_under_mm(const Eigen::Vector3d& p_mm) const;
  static constexpr double kAtFloorMm = 0.05;

 private:
  ContourAngle frame_;
  std::array<double, kBins> deepest_n_mm_{};  // the least p·n̂ reached (+inf: never reached)
  std::array<double, kBins> bone_under_mm_{};
};

}  // namespace cranio::execution
