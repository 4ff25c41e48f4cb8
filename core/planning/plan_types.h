// Inputs and outputs of the dual-contour adaptive spiral planner (paper §IV-A).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "util/coded_error.h"

namespace cranio::planning {

// All lengths mm, angles rad, in the model frame. Defaults are documented in docs/planner.md.
struct PlanRequest {
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();  // o
  std::optional<Eigen::Vector3d> axis;       // n̂, pointing out of the skull; absent: outer normal
  bool center_on_surface = false;            // centre is a surface point: o is moved along -n̂ to
                                             // mid-bone so the cylinder straddles the skull
  double radius_mm = 10.0;                   // R: the window's radius (tool-tip path)
  double depth_mm = 40.0;                    // d: cylinder height, centred on o
  double depth_per_turn_mm = 0.5;            // P
  double tilt_rad = 75.0 * M_PI / 180;       // θ: tool Y axis vs path tangent
  std::optional<Eigen::Vector3d> x_init;     // reference for the tool X axis (default u)
  std::optional<Eigen::Vector3d> reference;  // Gram–Schmidt reference for u (default world)
  double phi_start_rad = 0.0;
  int samples_per_turn = 360;        // contour and spiral resolution
  double waypoint_spacing_mm = 0.5;  // output resampling
  double smoothing_sigma_mm = 1.0;   // Gaussian smoothing of orientations (0: off)
  double dura_margin_mm = 0.0;       // planned inner contour this far above the inner surface
  double tool_radius_mm = 2.0;       // the 4 mm ball-end cutter
  double feed_mm_s = 1.0;            // for the expected milling time
  double min_thickness_mm = 1.0, max_thickness_mm = 20.0;
  // Air gaps along a wall line narrower than this lie inside the bone (diploic channels,
  // emissary canals, diploë below the CT threshold); the first wider one ends the bone unless
  // the neighbouring lines show it is a pocket (docs/planner.md, "Inner surface").
  double merge_gap_mm = 4.0;
  double max_hole_deg = 5.0;            // gaps in a contour up to this are interpolated
  double max_surface_slope_deg = 80.0;  // steeper contour steps between wall lines are jumps
  // Raise waypoints along n̂ where the ball (not only its tip) would reach below the planned
  // inner surface: its side over a slope across the groove, its underside when the tool leans
  // (ball_clearance.h). false: the tip on the inner contour, as the paper.
  bool ball_clearance = true;
};

struct ContourSample {
  double phi_rad;
  double rho_mm;
  double z_mm;
  Eigen::Vector3d point_mm;
  bool interpolated = false;  // filled across a hole in the mesh
};

// Air gaps along the wall lines and what the planner made of them, grouped by kind over
// neighbouring lines.
struct GapReport {
  std::string kind;         // "merged": narrower than merge_gap_mm, inside the bone;
                            // "crossed": wider, crossed because the neighbouring lines show
                            // a pocket (a sinus, a wide diploic cavity); "beyond": between the
                            // planned inner surface and more bone further in
  double from_deg, to_deg;  // φ range of the wall lines (inclusive)
  int lines = 0;
  double width_min_mm, width_max_mm;  // air along the wall line
  double depth_min_mm, depth_max_mm;  // from the outer contour to the gap's top
};

struct PlanWarning {
  std::string code;  // "air_cavity_crossed", "bone_beyond_inner_surface"
  std::string message;
  nlohmann::json details;  // phi_ranges and the widths, as in the gap reports
};

struct Waypoint {
  Eigen::Vector3d position_mm;     // tool tip
  Eigen::Quaterniond orientation;  // TCP frame in the model frame; Y is the tool axis
  double phi_rad;
  double alpha;
  int turn;
  double progress;  // ξ along its trajectory, by arc length
  // How far the ball's clearance raised this point along n̂ (ball_clearance.h): the side
  // excess of the slope under the ball plus its lean. The executor trusts the ring to mean a
  // shell only where it is small (executor.h, ring_trust_clearance_mm).
  double clearance_mm = 0;
};

struct PlanResult {
  Eigen::Vector3d origin_mm, u, v, n;
  std::vector<ContourSample> outer, inner;  // one sample per φ_j, j < samples_per_turn
  std::vector<double> thickness_mm;         // outer z − inner z along n̂, per φ_j
  int n_turns = 0;
  double delta_h_mm = 0;  // ΔH: largest outer–inner distance
  double theta_total_rad = 0;
  std::vector<Waypoint> main_path, aux_path;
  double main_length_mm = 0, aux_length_mm = 0;
  double expected_time_s = 0;  // (main + aux length) / feed
  size_t candidate_triangles = 0;
  std::vector<GapReport> gaps;
  std::vector<PlanWarning> warnings;
  // The largest raise the ball's clearance applied, and where: T_aux's (mean and largest)
  // and T_main's largest (0 when request.ball_clearance is false).
  double clearance_aux_mean_mm = 0, clearance_aux_max_mm = 0, clearance_main_max_mm = 0;
};

// A plan that cannot be made, with a machine-readable code and details (the φ ranges, the
// field) that the API returns as a 422.
class PlanError : public CodedError {
 public:
  using CodedError::CodedError;
};

}  // namespace cranio::planning
