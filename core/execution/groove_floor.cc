#include "execution/groove_floor.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace cranio::execution {

void GrooveFloor::reset(const ContourAngle& frame) {
  frame_ = frame;
  deepest_n_mm_.fill(std::numeric_limits<double>::infinity());
  bone_under_mm_.fill(std::numeric_limits<double>::infinity());
}

void GrooveFloor::reach(const Eigen::Vector3d& tip_mm, double remaining_mm) {
  const size_t b = size_t(frame_.bin_of(tip_mm, kBins));
  auto& d = deepest_n_mm_[b];
  auto& r = bone_under_mm_[b];
  const double z = tip_mm.dot(frame_.n());
  if (z > d + kAtFloorMm) return;  // above the floor: says nothing about what is under it
  // A floor more than kAtFloorMm deeper forgets what rang under the old one.
  if (!(z >= d - kAtFloorMm)) r = std::numeric_limits<double>::infinity();
  r = std::min(r, remaining_mm);
  d = std::min(d, z);
}

double GrooveFloor::bone_under_mm(const Eigen::Vector3d& p_mm) const {
  return bone_under_mm_[size_t(frame_.bin_of(p_mm, kBins))];
}

double GrooveFloor::above_mm(const Eigen::Vector3d& p_mm) const {
  const double d = deepest_n_mm_[size_t(frame_.bin_of(p_mm, kBins))];
  return std::isfinite(d) ? p_mm.dot(frame_.n()) - d : 0.0;
}

}  // namespace cranio::execution
