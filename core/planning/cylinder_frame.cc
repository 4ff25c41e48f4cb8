#include "planning/cylinder_frame.h"

#include <Eigen/Geometry>
#include <cmath>

namespace cranio::planning {

Eigen::Vector3d CylinderFrame::point(double phi_rad, double rho_mm, double z_mm) const {
  return origin_mm + rho_mm * (std::cos(phi_rad) * u + std::sin(phi_rad) * v) + z_mm * n;
}

Eigen::Vector3d CylinderFrame::cylindrical(const Eigen::Vector3d& p_mm) const {
  const Eigen::Vector3d r = p_mm - origin_mm;
  const double x = r.dot(u), y = r.dot(v);
  double phi = std::atan2(y, x);
  if (phi < 0) phi += 2 * M_PI;
  return {phi, std::hypot(x, y), r.dot(n)};
}

std::optional<CylinderFrame> make_cylinder_frame(const Eigen::Vector3d& origin_mm,
                                                 const Eigen::Vector3d& axis,
                                                 const std::optional<Eigen::Vector3d>& reference) {
  if (!axis.allFinite() || !origin_mm.allFinite() || axis.norm() < 1e-9) return std::nullopt;
  CylinderFrame f;
  f.origin_mm = origin_mm;
  f.n = axis.normalized();
  constexpr double kMaxAlignment = 0.99;  // |cos| above this (≈ 8°) counts as parallel
  Eigen::Vector3d ref = reference.value_or(Eigen::Vector3d::Zero());
  if (!ref.allFinite() || ref.norm() < 1e-9 ||
      std::abs(ref.normalized().dot(f.n)) > kMaxAlignment) {
    Eigen::Index least = 0;
    f.n.cwiseAbs().minCoeff(&least);
    ref = Eigen::Vector3d::Unit(least);
  }
  f.u = (ref - ref.dot(f.n) * f.n).normalized();
  f.v = f.n.cross(f.u);
  return f;
}

}  // namespace cranio::planning
