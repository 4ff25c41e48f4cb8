// Angles about the window's axis, from a centre, a unit axis n̂ (out of the skull) and a
// direction u ⟂ n̂ at angle 0: how the arcs of completion and the groove's floor are binned.
#pragma once

#include <Eigen/Geometry>
#include <cmath>

namespace cranio::execution {

class ContourAngle {
 public:
  // u need not be ⟂ n: its part along n is dropped.
  void reset(const Eigen::Vector3d& centre_mm, const Eigen::Vector3d& n, const Eigen::Vector3d& u) {
    centre_ = centre_mm;
    n_ = n.normalized();
    u_ = (u - u.dot(n_) * n_).normalized();
    v_ = n_.cross(u_);
  }
  // p's angle about n̂ from u, in [0, 2π).
  double of(const Eigen::Vector3d& p_mm) const {
    const Eigen::Vector3d d = p_mm - centre_;
    const double a = std::atan2(d.dot(v_), d.dot(u_));
    return a < 0 ? a + 2 * M_PI : a;
  }
  // Which of `bins` equal sectors p lies in.
  int bin_of(const Eigen::Vector3d& p_mm, int bins) const {
    const int b = static_cast<int>(of(p_mm) / (2 * M_PI) * bins);
    return b < bins ? b : bins - 1;
  }
  const Eigen::Vector3d& n() const { return n_; }

 private:
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero(), n_ = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d u_ = Eigen::Vector3d::UnitX(), v_ = Eigen::Vector3d::UnitY();
};

}  // namespace cranio::execution
