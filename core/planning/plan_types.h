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
  double merge_gap_mm = 0.3;  // bone intervals closer than this are one (noise, pores)
  double max_hole_deg = 5.0;  // gaps in a contour up to this are interpolated
};

struct ContourSample {
  double phi_rad;
  double rho_mm;
  double z_mm;
  Eigen::Vector3d point_mm;
  bool interpolated = false;  // filled across a hole in the mesh
};

struct Waypoint {
  Eigen::Vector3d position_mm;     // tool tip
  Eigen::Quaterniond orientation;  // TCP frame in the model frame; Y is the tool axis
  double phi_rad;
  double alpha;
  int turn;
  double progress;  // ξ along its trajectory, by arc length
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
};

// A plan that cannot be made, with a machine-readable code and details (the φ ranges, the
// field) that the API returns as a 422.
class PlanError : public CodedError {
 public:
  using CodedError::CodedError;
};

}  // namespace cranio::planning
