// A trajectory in the robot base frame, parametrised by arc length: what the executors follow.
// Positions interpolate linearly between waypoints, orientations by slerp.
#pragma once

#include <Eigen/Geometry>
#include <vector>

namespace cranio::execution {

struct PathPoint {
  Eigen::Vector3d p_mm;
  Eigen::Quaterniond q;
  double s_mm = 0;             // arc length from the first point
  double xi = 0;               // progress ξ as planned
  double turn_rad_per_mm = 0;  // of the segment from here to the next point
  double clearance_mm = 0;     // the planner's ball-clearance raise here (Waypoint::clearance_mm)
};

class Path {
 public:
  Path() = default;
  // Waypoints already in the base frame. Throws std::invalid_argument on fewer than 2 points
  // or non-finite values.
  explicit Path(std::vector<PathPoint> points);

  double length_mm() const { return points_.empty() ? 0 : points_.back().s_mm; }
  bool empty() const { return points_.empty(); }
  const std::vector<PathPoint>& points() const { return points_; }
  // A closed loop (first and last point within 1 mm): arc length wraps around.
  bool closed() const { return closed_; }

  // Pose and ξ at arc length s (clamped to the path). `hint` speeds up monotone walks.
  Eigen::Isometry3d pose_at(double s_mm, size_t* hint = nullptr) const;
  double xi_at(double s_mm, size_t* hint = nullptr) const;
  // How fast the tool frame turns along the path at s: rad per mm of arc (its segment's).
  double turn_rad_per_mm(double s_mm, size_t* hint = nullptr) const;
  // The same path moved by `offset_mm` (T_mod = T_aux + δ).
  Path translated(const Eigen::Vector3d& offset_mm) const;
  // This path becomes `from` moved by `offset_mm`, in place: no allocation when it already
  // has as many points (a copy of `from` made beforehand), so a control cycle may call it.
  // Throws std::invalid_argument for a non-finite offset.
  void assign_translated(const Path& from, const Eigen::Vector3d& offset_mm);
  // Point i moves by −by_mm[i]·n, in place (a control cycle may call it). Arc lengths are
  // kept: the path's parameter, not its length, after a move along n.
  void lower(const std::vector<double>& by_mm, const Eigen::Vector3d& n);

 private:
  size_t segment(double s_mm, size_t* hint) const;
  std::vector<PathPoint> points_;
  bool closed_ = false;
};

}  // namespace cranio::execution
