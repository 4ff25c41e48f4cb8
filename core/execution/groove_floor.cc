#include "execution/groove_floor.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace cranio::execution {

void GrooveFloor::reset(const Eigen::Vector3d& centre_mm, const Eigen::Vector3d& n,
                        const Eigen::Vector3d& u) {
  centre_ = centre_mm;
  n_ = n.normalized();
  u_ = (u - u.dot(n_) * n_).normalized();
  v_ = n_.cross(u_);
  deepest_n_mm_.fill(std::numeric_limits<double>::infinity());
  bone_under_mm_.fill(std::numeric_limits<double>::infinity());
}

int GrooveFloor::bin_of(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - centre_;
  double a = std::atan2(d.dot(v_), d.dot(u_));
  if (a < 0) a += 2 * M_PI;
  return std::min(kBins - 1, static_cast<int>(a / (2 * M_PI) * kBins));
}

void GrooveFloor::reach(const Eigen::Vector3d& tip_mm, double remaining_mm) {
  const size_t b = size_t(bin_of(tip_mm));
  auto& d = deepest_n_mm_[b];
  auto& r = bone_under_mm_[b];
  const double z = tip_mm.dot(n_);
  if (z > d + kAtFloorMm) return;  // above the floor: says nothing about what is under it
  // A floor more than kAtFloorMm deeper forgets what rang under the old one.
  if (!(z >= d - kAtFloorMm)) r = std::numeric_limits<double>::infinity();
  r = std::min(r, remaining_mm);
  d = std::min(d, z);
}

double GrooveFloor::bone_under_mm(const Eigen::Vector3d& p_mm) const {
  return bone_under_mm_[size_t(bin_of(p_mm))];
}

double GrooveFloor::above_mm(const Eigen::Vector3d& p_mm) const {
  const double d = deepest_n_mm_[size_t(bin_of(p_mm))];
  return std::isfinite(d) ? p_mm.dot(n_) - d : 0.0;
}

}  // namespace cranio::execution
