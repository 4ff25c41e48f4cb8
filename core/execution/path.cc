#include "execution/path.h"

#include <algorithm>
#include <stdexcept>

namespace cranio::execution {

Path::Path(std::vector<PathPoint> points) : points_(std::move(points)) {
  if (points_.size() < 2) throw std::invalid_argument("a path needs at least two waypoints");
  points_[0].s_mm = 0;
  for (size_t i = 0; i < points_.size(); ++i) {
    if (!points_[i].p_mm.allFinite() || !points_[i].q.coeffs().allFinite())
      throw std::invalid_argument("waypoint " + std::to_string(i) + " is not finite");
    points_[i].q.normalize();
    if (i > 0) {
      // Keep consecutive quaternions in one hemisphere so slerp takes the short way.
      if (points_[i].q.dot(points_[i - 1].q) < 0) points_[i].q.coeffs() *= -1;
      points_[i].s_mm = points_[i - 1].s_mm + (points_[i].p_mm - points_[i - 1].p_mm).norm();
    }
  }
  for (size_t i = 0; i + 1 < points_.size(); ++i) {
    const double ds = points_[i + 1].s_mm - points_[i].s_mm;
    points_[i].turn_rad_per_mm =
        ds > 1e-9 ? points_[i].q.angularDistance(points_[i + 1].q) / ds : 0;
  }
  closed_ = (points_.front().p_mm - points_.back().p_mm).norm() < 1.0;
}

double Path::turn_rad_per_mm(double s, size_t* hint) const {
  return points_[segment(std::clamp(s, 0.0, length_mm()), hint)].turn_rad_per_mm;
}

size_t Path::segment(double s, size_t* hint) const {
  // A hint is a segment's first point: the last point starts none.
  size_t i = hint && *hint + 1 < points_.size() ? *hint : 0;
  if (i == 0 || points_[i].s_mm > s) {
    // From the start: the first segment whose end reaches s, found by bisection (a spiral has
    // thousands of points, and the executor asks without a hint every cycle).
    const auto end = std::lower_bound(points_.begin() + 1, points_.end() - 1, s,
                                      [](const PathPoint& p, double v) { return p.s_mm < v; });
    i = static_cast<size_t>(end - points_.begin()) - 1;
  }
  while (i + 2 < points_.size() && points_[i + 1].s_mm < s) ++i;
  if (hint) *hint = i;
  return i;
}

Eigen::Isometry3d Path::pose_at(double s, size_t* hint) const {
  s = std::clamp(s, 0.0, length_mm());
  const size_t i = segment(s, hint), j = i + 1;
  const double span = points_[j].s_mm - points_[i].s_mm;
  const double w = span > 0 ? std::clamp((s - points_[i].s_mm) / span, 0.0, 1.0) : 0.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = points_[i].q.slerp(w, points_[j].q).toRotationMatrix();
  T.translation() = (1 - w) * points_[i].p_mm + w * points_[j].p_mm;
  return T;
}

double Path::xi_at(double s, size_t* hint) const {
  s = std::clamp(s, 0.0, length_mm());
  const size_t i = segment(s, hint), j = i + 1;
  const double span = points_[j].s_mm - points_[i].s_mm;
  const double w = span > 0 ? std::clamp((s - points_[i].s_mm) / span, 0.0, 1.0) : 0.0;
  return (1 - w) * points_[i].xi + w * points_[j].xi;
}

Path Path::translated(const Eigen::Vector3d& offset_mm) const {
  std::vector<PathPoint> moved = points_;
  for (auto& p : moved) p.p_mm += offset_mm;
  return Path(std::move(moved));
}

void Path::assign_translated(const Path& from, const Eigen::Vector3d& offset_mm) {
  if (!offset_mm.allFinite()) throw std::invalid_argument("path offset is not finite");
  points_.resize(from.points_.size());
  for (size_t i = 0; i < points_.size(); ++i) {
    points_[i] = from.points_[i];
    points_[i].p_mm += offset_mm;
  }
  closed_ = from.closed_;
}

void Path::lower(const std::vector<double>& by_mm, const Eigen::Vector3d& n) {
  if (by_mm.size() != points_.size())
    throw std::invalid_argument("path lowering: one depth per point is needed");
  for (size_t i = 0; i < points_.size(); ++i) points_[i].p_mm -= by_mm[i] * n;
}

}  // namespace cranio::execution
