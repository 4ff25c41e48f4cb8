#include "plan_checker.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

#include "planning/cylinder_frame.h"

namespace cranio::testing {
namespace {

// The truth along the wall line through `p` parallel to n (z along n from o, as the plan's).
struct LineTruth {
  LineCaster::Line line;
  WallTruth wall;
  double outer_z = 0, inner_z = 0;
};

LineTruth truth_through(const LineCaster& caster, const Eigen::Vector3d& o,
                        const Eigen::Vector3d& n, const Eigen::Vector3d& p, double half_depth_mm,
                        double cavity_gap_mm) {
  const Eigen::Vector3d foot = p - (p - o).dot(n) * n;  // the line's point at z = 0
  LineTruth t;
  t.line = caster.bone(foot + half_depth_mm * n, -n, 2 * half_depth_mm);
  t.wall = wall_truth(t.line, cavity_gap_mm);
  t.outer_z = half_depth_mm - t.wall.outer_t_mm;
  t.inner_z = half_depth_mm - t.wall.inner_t_mm;
  return t;
}

double phi_deg(double phi_rad) {
  const double d = std::fmod(phi_rad * 180 / M_PI, 360.0);
  return d < 0 ? d + 360 : d;
}

Verdict fail(const std::string& what, double phi_rad, double z, double truth_z) {
  std::ostringstream s;
  s << what << " at φ " << phi_deg(phi_rad) << "°: z " << z << " mm, true " << truth_z << " mm";
  return {false, s.str()};
}

// The wall lines of the request's cylinder and the truth on each.
std::vector<LineTruth> wall_truths(const LineCaster& caster, const planning::PlanRequest& r,
                                   const planning::CylinderFrame& f, const CheckOptions& opt) {
  std::vector<LineTruth> out;
  for (int j = 0; j < r.samples_per_turn; ++j) {
    const double phi = 2 * M_PI * j / r.samples_per_turn;
    out.push_back(truth_through(caster, f.origin_mm, f.n, f.point(phi, r.radius_mm, 0),
                                0.5 * r.depth_mm, opt.cavity_gap_mm));
  }
  return out;
}

bool thickness_ok(const LineTruth& t, const planning::PlanRequest& r) {
  const double thickness = t.outer_z - t.inner_z;
  return t.wall.hit && thickness >= r.min_thickness_mm && thickness <= r.max_thickness_mm;
}

// Lines j whose φ lies within a reported range, widened by `margin` samples each side.
std::vector<int> lines_in(const nlohmann::json& ranges, int m, int margin) {
  std::vector<int> out;
  for (const auto& range : ranges) {
    const double step = 360.0 / m;
    const int from = static_cast<int>(std::floor(range["from_deg"].get<double>() / step + 1e-6));
    const int to = static_cast<int>(std::ceil(range["to_deg"].get<double>() / step - 1e-6));
    for (int j = from - margin; j <= to + margin; ++j) out.push_back(((j % m) + m) % m);
  }
  return out;
}

}  // namespace

Verdict check_plan(const LineCaster& caster, const planning::PlanResult& plan,
                   const planning::PlanRequest& r, const CheckOptions& opt) {
  const double half = 0.5 * r.depth_mm, tol = opt.tolerance_mm;
  for (const auto& w : plan.aux_path) {
    const auto t =
        truth_through(caster, plan.origin_mm, plan.n, w.position_mm, half, opt.cavity_gap_mm);
    const double z = (w.position_mm - plan.origin_mm).dot(plan.n);
    if (!t.wall.hit) return fail("T_aux over no bone", w.phi_rad, z, 0);
    // The tip on the inner surface, or above it by the ball's clearance (at most half the tool
    // radius, ball_clearance.h): never below it.
    const double above = r.ball_clearance ? 0.5 * r.tool_radius_mm : 0.0;
    if (z < t.inner_z - tol || z > t.inner_z + above + tol)
      return fail("T_aux off the inner surface", w.phi_rad, z, t.inner_z);
  }
  for (size_t k = 0; k < plan.main_path.size(); k += opt.main_stride) {
    const auto& w = plan.main_path[k];
    const auto t =
        truth_through(caster, plan.origin_mm, plan.n, w.position_mm, half, opt.cavity_gap_mm);
    const double z = (w.position_mm - plan.origin_mm).dot(plan.n);
    if (!t.wall.hit) return fail("T_main over no bone", w.phi_rad, z, 0);
    if (z > t.outer_z + tol) return fail("T_main above the outer surface", w.phi_rad, z, t.outer_z);
    if (z < t.inner_z - tol) return fail("T_main below the inner surface", w.phi_rad, z, t.inner_z);
  }
  return {true, "plan checked"};
}

Verdict check_refusal(const LineCaster& caster, const planning::PlanError& error,
                      const planning::PlanRequest& r, const CheckOptions& opt) {
  const auto frame = planning::make_cylinder_frame(r.center_mm, *r.axis, r.reference);
  const auto truth = wall_truths(caster, r, *frame, opt);
  const int m = r.samples_per_turn;
  const auto& details = error.details();
  if (!details.contains("phi_ranges") || details["phi_ranges"].empty())
    return {false, error.code() + " without φ ranges"};
  const std::string code = error.code();
  const bool jump = code == "contour_discontinuous";
  for (int j : lines_in(details["phi_ranges"], m, jump ? 3 : 0)) {
    const auto& t = truth[j];
    const bool no_bone = t.line.runs.empty() && !t.line.ends_in_bone;
    if (code == "cylinder_outside_skull" && (no_bone || t.line.first_leaves))
      return {true, "no bone on the wall line at φ " + std::to_string(j * 360 / m)};
    // Without trusted normals (too many holes for 90 % of lines to see an outward face
    // first) the planner cannot tell a line through a hole in the outer surface, which only
    // leaves bone, from one that never leaves it: both are "no inner surface".
    if (code == "no_inner_surface" && t.line.runs.empty() &&
        (t.line.ends_in_bone || t.line.first_leaves))
      return {true, "no bone entered and left at φ " + std::to_string(j * 360 / m)};
    if (code == "implausible_thickness" && t.wall.hit && !thickness_ok(t, r))
      return {true, "thickness out of range at φ " + std::to_string(j * 360 / m)};
    if (!jump) continue;
    const auto& next = truth[(j + 1) % m];
    if (!thickness_ok(t, r) || !thickness_ok(next, r))
      return {true, "no valid true contour at φ " + std::to_string(j * 360 / m)};
    const bool outer = details.value("contour", "") == "outer";
    const double step =
        outer ? std::abs(t.outer_z - next.outer_z) : std::abs(t.inner_z - next.inner_z);
    const double arc_mm = 2 * M_PI * r.radius_mm / m;
    if (step > 0.25 + std::tan(r.max_surface_slope_deg * M_PI / 180) * arc_mm)
      return {true, "the true contour jumps " + std::to_string(step) + " mm at φ " +
                        std::to_string(j * 360 / m)};
  }
  return {false, code + " not seen by the line caster: " + error.what()};
}

Eigen::Vector3d surface_normal(const LineCaster& caster, const Eigen::Vector3d& point_mm,
                               const Eigen::Vector3d& outward_guess, double patch_radius_mm) {
  const Eigen::Vector3d g = outward_guess.normalized();
  const Eigen::Vector3d e1 = g.unitOrthogonal(), e2 = g.cross(e1);
  std::vector<Eigen::Vector3d> hits;
  for (int a = -3; a <= 3; ++a)
    for (int b = -3; b <= 3; ++b) {
      const Eigen::Vector3d from = point_mm + patch_radius_mm / 3 * (a * e1 + b * e2) + 30 * g;
      if (auto h = caster.first_hit(from, -g, 60)) hits.push_back(*h);
    }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& h : hits) mean += h;
  mean /= static_cast<double>(hits.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& h : hits) cov += (h - mean) * (h - mean).transpose();
  const Eigen::Vector3d n =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  return n.dot(g) >= 0 ? n : -n;
}

}  // namespace cranio::testing
