// The dual-contour adaptive spiral planner (paper §IV-A) end to end: frame, contours,
// spiral, tool frames, smoothing, resampling. Pure computation: no I/O.
#pragma once

#include "geometry/triangle_mesh.h"
#include "planning/plan_types.h"

namespace cranio::planning {

// Throws PlanError: "invalid_parameter" (details.field), "degenerate_axis",
// "no_surface_near_center", or a contour error (see contours.h).
PlanResult plan(const geometry::TriangleMesh& mesh, const PlanRequest& request);

// Outward surface normal of the mesh near `point_mm` (area-weighted over triangles within
// `radius_mm` that face away from the mesh's centre). std::nullopt if none.
std::optional<Eigen::Vector3d> outer_normal_near(const geometry::TriangleMesh& mesh,
                                                 const Eigen::Vector3d& point_mm, double radius_mm);

}  // namespace cranio::planning
