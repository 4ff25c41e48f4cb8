// The ball's clearance over the planned inner surface. A path point is the tool's tip; the
// cutter is a ball, and where the inner surface slopes across the groove, or the tool leans
// (the tool axis follows the spiral's tangent at θ, 40° off n̂ where the contour dips fast),
// the ball's side or its lowest point reaches below the surface while the tip is on it: by
// r(1/cos s − 1) on a slope s, by r(1 − cos β) for a lean β. On anatomical skulls that was up
// to 0.6 mm (docs/planner.md, "The ball's clearance"): the dura exposed first by the side of the
// ball, the breakthrough latched there, and T_mod one δ too high everywhere else (a shell).
// Every waypoint is raised along n̂ just enough that no part of the ball is below the planned
// inner surface (its dura margin included), from the inner surface sampled on rings about the
// contour's own.
#pragma once

#include <optional>
#include <vector>

#include "planning/contours.h"

namespace cranio::planning {

// The planned inner surface as heights along n̂ over the plane ⟂ n̂: rings of inner-contour
// samples at several radii (each as extract_contours returns them, one per φ_j), interpolated
// bilinearly in (ρ, φ); a point inside the smallest ring or outside the largest takes the
// nearest ring's height.
class InnerSurfaceRings {
 public:
  // Rings must share the sample count; they may come in any order.
  void add(double rho_mm, std::vector<ContourSample> inner);
  bool empty() const { return rings_.empty(); }
  double z_at(double rho_mm, double phi_rad) const;  // requires !empty()
  double max_z_mm() const { return max_z_mm_; }      // the highest sample of any ring

 private:
  struct Ring {
    double rho_mm;
    std::vector<double> z_mm;
  };
  std::vector<Ring> rings_;  // by ascending ρ
  double max_z_mm_ = -1e300;
  double ring_z(const Ring& r, double phi_rad) const;
  static bool below(double rho_mm, const Ring& ring);  // the rings' order, for upper_bound
};

struct ClearanceResult {
  double max_raise_mm = 0;  // the largest raise applied
  int capped = 0;           // waypoints that needed more than the cap (raised by the cap only)
};

// Raises each waypoint along frame.n so that the ball of radius r (centre at the tip, r back
// along the tool axis, TCP y into the bone) is nowhere below `surface`, by at most cap_mm
// (a larger need is an inner surface the planner doubts, not a slope; the plan warns).
ClearanceResult keep_ball_above(const InnerSurfaceRings& surface, const CylinderFrame& frame,
                                double tool_radius_mm, double cap_mm, std::vector<Waypoint>* path);

// The rings about R a ball (with its lean) can reach: R ± (2r + 0.5) every 1 mm, from the
// walls of the same mesh (the triangles near that annulus, filtered once); a ring whose contours
// cannot be made (off the skull, a hole) is left out.
InnerSurfaceRings inner_rings(const geometry::TriangleMesh& mesh, const CylinderFrame& frame,
                              const PlanRequest& req, const Contours& at_radius);

}  // namespace cranio::planning
