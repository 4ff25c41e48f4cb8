#include "planning/planner.h"

#include <cmath>

#include "planning/ball_clearance.h"
#include "planning/contours.h"
#include "planning/spiral.h"
#include "planning/tool_orientation.h"
#include "planning/wall_intersector.h"
#include "util/format.h"

namespace cranio::planning {
namespace {

void check(bool ok, const std::string& field, const std::string& message) {
  if (!ok) throw PlanError("invalid_parameter", field + ": " + message, {{"field", field}});
}

void validate(const PlanRequest& r) {
  check(r.center_mm.allFinite(), "center_mm", "must be three finite numbers");
  check(r.depth_per_turn_mm > 0, "depth_per_turn_mm", "P must be > 0");
  check(r.depth_per_turn_mm <= 5, "depth_per_turn_mm", "P must be <= 5 mm per turn");
  check(r.radius_mm >= r.tool_radius_mm, "radius_mm",
        "R must be at least the tool radius (" + fmt_number(r.tool_radius_mm) + " mm)");
  check(r.radius_mm <= 60, "radius_mm", "R must be <= 60 mm");
  check(r.tool_radius_mm > 0, "tool_radius_mm", "must be > 0");
  check(r.depth_mm > 0 && r.depth_mm <= 200, "depth_mm", "d must be in (0, 200] mm");
  check(r.tilt_rad > 0 && r.tilt_rad < M_PI, "tilt_deg", "θ must be in (0°, 180°)");
  check(r.waypoint_spacing_mm > 0 && r.waypoint_spacing_mm <= 10, "waypoint_spacing_mm",
        "must be in (0, 10] mm");
  check(r.samples_per_turn >= 36 && r.samples_per_turn <= 7200, "samples_per_turn",
        "must be in [36, 7200]");
  check(r.smoothing_sigma_mm >= 0 && r.smoothing_sigma_mm <= 20, "smoothing_sigma_mm",
        "must be in [0, 20] mm");
  check(r.dura_margin_mm >= 0 && r.dura_margin_mm < r.min_thickness_mm, "dura_margin_mm",
        "must be >= 0 and below min_thickness_mm");
  check(r.feed_mm_s > 0, "feed_mm_s", "must be > 0");
  check(r.min_thickness_mm > 0 && r.min_thickness_mm < r.max_thickness_mm, "min_thickness_mm",
        "need 0 < min_thickness_mm < max_thickness_mm");
  check(r.merge_gap_mm >= 0 && r.merge_gap_mm <= 20, "merge_gap_mm", "must be in [0, 20] mm");
  check(r.max_hole_deg >= 0 && r.max_hole_deg <= 45, "max_hole_deg", "must be in [0, 45]");
  check(r.max_surface_slope_deg > 0 && r.max_surface_slope_deg < 90, "max_surface_slope_deg",
        "must be in (0, 90) degrees");
}

// Tool frames for T_main and T_aux as one sequence: the tangent, the sign continuity and the
// Gaussian smoothing run across the seam, so T_aux starts in T_main's last frame. (Framed and
// smoothed apart, the two ends disagreed by ~5°: a step the robot had to turn in one cycle.)
void finish(const std::vector<SpiralPoint>& main_dense, const std::vector<SpiralPoint>& aux_dense,
            const CylinderFrame& frame, const Eigen::Vector3d& x_init, const PlanRequest& req,
            PlanResult* out) {
  std::vector<SpiralPoint> dense = main_dense;
  dense.insert(dense.end(), aux_dense.begin(), aux_dense.end());
  auto q = tool_frames(dense, frame.n, x_init, req.tilt_rad);
  make_sign_continuous(q);
  double dense_length = 0;
  for (size_t k = 1; k < dense.size(); ++k)
    dense_length += (dense[k].position_mm - dense[k - 1].position_mm).norm();
  const double dense_step = dense.size() > 1 ? dense_length / double(dense.size() - 1) : 1.0;
  smooth(q, dense_step > 0 ? req.smoothing_sigma_mm / dense_step : 0.0);
  const auto split = q.begin() + static_cast<std::ptrdiff_t>(main_dense.size());
  const std::vector<Eigen::Quaterniond> q_main(q.begin(), split), q_aux(split, q.end());
  out->main_path = resample(main_dense, q_main, req.waypoint_spacing_mm, &out->main_length_mm);
  out->aux_path = resample(aux_dense, q_aux, req.waypoint_spacing_mm, &out->aux_length_mm);
}

double path_length_mm(const std::vector<Waypoint>& path) {
  double length = 0;
  for (size_t k = 1; k < path.size(); ++k)
    length += (path[k].position_mm - path[k - 1].position_mm).norm();
  return length;
}

// The ball kept above the planned inner surface (ball_clearance.h), after the frames: the
// lean is part of it. A raise larger than half the tool radius is not a slope but an inner
// surface that differs ring to ring (a pocket taken on one, not the next): the plan warns.
void apply_ball_clearance(const geometry::TriangleMesh& mesh, const CylinderFrame& frame,
                          const PlanRequest& req, const Contours& contours, PlanResult* out) {
  const InnerSurfaceRings rings = inner_rings(mesh, frame, req, contours);
  const double cap_mm = 0.5 * req.tool_radius_mm;
  const ClearanceResult main =
      keep_ball_above(rings, frame, req.tool_radius_mm, cap_mm, &out->main_path);
  const ClearanceResult aux =
      keep_ball_above(rings, frame, req.tool_radius_mm, cap_mm, &out->aux_path);
  double sum = 0;
  for (const auto& w : out->aux_path) sum += w.clearance_mm;
  out->clearance_aux_mean_mm = out->aux_path.empty() ? 0 : sum / double(out->aux_path.size());
  out->clearance_aux_max_mm = aux.max_raise_mm;
  out->clearance_main_max_mm = main.max_raise_mm;
  out->main_length_mm = path_length_mm(out->main_path);
  out->aux_length_mm = path_length_mm(out->aux_path);
  if (main.capped + aux.capped > 0)
    out->warnings.push_back(
        {"ball_clearance_capped",
         "the inner surface under the ball would need the path raised more than " +
             fmt_number(cap_mm) + " mm at " + std::to_string(main.capped + aux.capped) +
             " waypoints; raised by " + fmt_number(cap_mm) +
             " mm there (the inner surface differs from one ring about the contour to the next)",
         {{"waypoints", main.capped + aux.capped}, {"cap_mm", cap_mm}}});
}

}  // namespace

std::optional<Eigen::Vector3d> outer_normal_near(const geometry::TriangleMesh& mesh,
                                                 const Eigen::Vector3d& point_mm,
                                                 double radius_mm) {
  const auto box = geometry::bounding_box(mesh);
  const Eigen::Vector3d centre = 0.5 * (box.min_mm + box.max_mm);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices_mm[t[0]];
    const Eigen::Vector3d& b = mesh.vertices_mm[t[1]];
    const Eigen::Vector3d& c = mesh.vertices_mm[t[2]];
    const Eigen::Vector3d mid = (a + b + c) / 3.0;
    if ((mid - point_mm).squaredNorm() > radius_mm * radius_mm) continue;
    const Eigen::Vector3d area_normal = 0.5 * (b - a).cross(c - a);
    // Keep the surface facing away from the skull's centre: the outer table, not the inner.
    if (area_normal.dot(mid - centre) > 0) sum += area_normal;
  }
  if (sum.norm() < 1e-12) return std::nullopt;
  return sum.normalized();
}

PlanResult plan(const geometry::TriangleMesh& mesh, const PlanRequest& req) {
  validate(req);
  if (mesh.triangles.empty()) throw PlanError("empty_mesh", "the model has no triangles");
  Eigen::Vector3d axis;
  if (req.axis) {
    axis = *req.axis;
  } else {
    auto normal = outer_normal_near(mesh, req.center_mm, std::max(3.0, 0.5 * req.radius_mm));
    if (!normal)
      throw PlanError("no_surface_near_center",
                      "no outer skull surface near the centre to take the normal from; give an "
                      "axis or a centre on the skull surface",
                      {{"field", "center_mm"}});
    axis = *normal;
  }
  const auto frame = make_cylinder_frame(req.center_mm, axis, req.reference);
  if (!frame)
    throw PlanError("degenerate_axis", "axis must be a non-zero finite vector",
                    {{"field", "axis"}});

  WallIntersector walls(mesh, *frame, req.radius_mm, 0.5 * req.depth_mm, req.samples_per_turn);
  const Contours contours = extract_contours(walls, *frame, req);
  const Spiral spiral = make_spiral(contours, *frame, req);

  PlanResult out;
  out.origin_mm = frame->origin_mm;
  out.u = frame->u;
  out.v = frame->v;
  out.n = frame->n;
  out.outer = contours.outer;
  out.inner = contours.inner;
  for (size_t j = 0; j < contours.outer.size(); ++j)
    out.thickness_mm.push_back(contours.outer[j].z_mm - contours.inner[j].z_mm +
                               req.dura_margin_mm);
  out.n_turns = spiral.n_turns;
  out.delta_h_mm = spiral.delta_h_mm;
  out.theta_total_rad = spiral.theta_total_rad;
  out.candidate_triangles = walls.candidate_triangles();
  out.gaps = contours.gaps;
  out.warnings = contours.warnings;

  const Eigen::Vector3d x_init = req.x_init.value_or(frame->u);
  finish(spiral.main_path, spiral.aux_path, *frame, x_init, req, &out);
  if (req.ball_clearance) apply_ball_clearance(mesh, *frame, req, contours, &out);
  out.expected_time_s = (out.main_length_mm + out.aux_length_mm) / req.feed_mm_s;
  return out;
}

}  // namespace cranio::planning
