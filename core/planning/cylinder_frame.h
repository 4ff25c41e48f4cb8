// The cylinder's local right-handed frame {u, v, n̂} at centre o (paper §IV-A, eq. (1)).
#pragma once

#include <Eigen/Core>
#include <optional>

namespace cranio::planning {

struct CylinderFrame {
  Eigen::Vector3d origin_mm;  // o
  Eigen::Vector3d u, v, n;    // u × v = n

  // Local cylindrical coordinates → model frame.
  Eigen::Vector3d point(double phi_rad, double rho_mm, double z_mm) const;
  // Model frame → (φ in [0, 2π), ρ, z).
  Eigen::Vector3d cylindrical(const Eigen::Vector3d& p_mm) const;
};

// Gram–Schmidt from a reference vector. Returns std::nullopt when n is degenerate (zero,
// not finite). When the reference is within ~8° of n̂ (or absent), the world axis least
// aligned with n̂ is used instead, so the frame is never singular.
std::optional<CylinderFrame> make_cylinder_frame(const Eigen::Vector3d& origin_mm,
                                                 const Eigen::Vector3d& axis,
                                                 const std::optional<Eigen::Vector3d>& reference);

}  // namespace cranio::planning
