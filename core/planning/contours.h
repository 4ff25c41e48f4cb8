// Outer and inner contours: where the cylinder wall meets the outer and inner skull surface.
#pragma once

#include "planning/plan_types.h"
#include "planning/wall_intersector.h"

namespace cranio::planning {

struct Contours {
  std::vector<ContourSample> outer, inner;
};

// For each wall line: the first entry into bone coming from outside (+n̂) and the matching
// exit, merging bone intervals split by gaps < merge_gap_mm. Short runs of lines with no
// valid pair (holes in the mesh) are interpolated; long runs raise PlanError naming the φ
// ranges: "cylinder_outside_skull", "no_inner_surface" or "implausible_thickness".
Contours extract_contours(const WallIntersector& walls, const CylinderFrame& frame,
                          const PlanRequest& request);

// "12°–40°, 300°–310°" style ranges of the flagged samples, for messages and details.
nlohmann::json phi_ranges_deg(const std::vector<bool>& flagged);

}  // namespace cranio::planning
