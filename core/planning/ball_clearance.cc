#include "planning/ball_clearance.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cranio::planning {

void InnerSurfaceRings::add(double rho_mm, std::vector<ContourSample> inner) {
  if (inner.empty()) throw std::invalid_argument("inner surface ring: no samples");
  if (!rings_.empty() && inner.size() != rings_.front().z_mm.size())
    throw std::invalid_argument("inner surface ring: every ring needs the same sample count");
  Ring r{rho_mm, {}};
  r.z_mm.reserve(inner.size());
  for (const auto& s : inner) r.z_mm.push_back(s.z_mm);
  rings_.insert(std::upper_bound(rings_.begin(), rings_.end(), rho_mm,
                                 [](double rho, const Ring& g) { return rho < g.rho_mm; }),
                std::move(r));
}

double InnerSurfaceRings::ring_z(const Ring& r, double phi_rad) const {
  // Samples at φ_j = 2πj/m (the wall lines'), periodic.
  const double m = static_cast<double>(r.z_mm.size());
  double x = phi_rad / (2 * M_PI) * m;
  x -= m * std::floor(x / m);
  const size_t j = std::min(static_cast<size_t>(x), r.z_mm.size() - 1);
  const double w = x - static_cast<double>(j);
  return (1 - w) * r.z_mm[j] + w * r.z_mm[(j + 1) % r.z_mm.size()];
}

double InnerSurfaceRings::z_at(double rho_mm, double phi_rad) const {
  if (rho_mm <= rings_.front().rho_mm) return ring_z(rings_.front(), phi_rad);
  if (rho_mm >= rings_.back().rho_mm) return ring_z(rings_.back(), phi_rad);
  const auto hi = std::upper_bound(rings_.begin(), rings_.end(), rho_mm,
                                   [](double rho, const Ring& g) { return rho < g.rho_mm; });
  const auto lo = hi - 1;
  const double w = (rho_mm - lo->rho_mm) / (hi->rho_mm - lo->rho_mm);
  return (1 - w) * ring_z(*lo, phi_rad) + w * ring_z(*hi, phi_rad);
}

ClearanceResult keep_ball_above(const InnerSurfaceRings& surface, const CylinderFrame& frame,
                                double tool_radius_mm, double cap_mm, std::vector<Waypoint>* path) {
  ClearanceResult result;
  if (surface.empty()) return result;
  const double r = tool_radius_mm;
  // The ball's underside sampled on a 0.1·r grid in the plane ⟂ n̂ (≈ 300 points): fine enough
  // that a missed sample costs < 0.01 mm on the slopes met (≤ 45°).
  const double step = 0.1 * r;
  const int k = static_cast<int>(std::ceil(r / step));
  for (auto& w : *path) {
    const Eigen::Vector3d centre =
        w.position_mm - r * (w.orientation * Eigen::Vector3d::UnitY());  // y into the bone
    const Eigen::Vector3d rel = centre - frame.origin_mm;
    const double cu = rel.dot(frame.u), cv = rel.dot(frame.v), cz = rel.dot(frame.n);
    double need = -1e300;  // the least centre height that keeps the ball above the surface
    for (int i = -k; i <= k; ++i)
      for (int j = -k; j <= k; ++j) {
        const double du = i * step, dv = j * step, d2 = du * du + dv * dv;
        if (d2 > r * r) continue;
        const double x = cu + du, y = cv + dv;
        const double z_in = surface.z_at(std::hypot(x, y), std::atan2(y, x));
        need = std::max(need, z_in + std::sqrt(r * r - d2));
      }
    const double raise = need - cz;
    if (raise <= 0) continue;
    if (raise > cap_mm) ++result.capped;
    const double applied = std::min(raise, cap_mm);
    w.position_mm += applied * frame.n;
    w.clearance_mm = applied;
    result.max_raise_mm = std::max(result.max_raise_mm, applied);
  }
  return result;
}

InnerSurfaceRings inner_rings(const geometry::TriangleMesh& mesh, const CylinderFrame& frame,
                              const PlanRequest& req, const Contours& at_radius) {
  InnerSurfaceRings rings;
  rings.add(req.radius_mm, at_radius.inner);
  const double reach = 2 * req.tool_radius_mm + 0.5;
  const int steps = static_cast<int>(std::ceil(reach / 0.5));
  for (int s = -steps; s <= steps; ++s) {
    const double rho = req.radius_mm + 0.5 * s;
    if (s == 0 || rho < 0.5) continue;
    PlanRequest ring = req;
    ring.radius_mm = rho;
    try {
      WallIntersector walls(mesh, frame, rho, 0.5 * req.depth_mm, req.samples_per_turn);
      rings.add(rho, extract_contours(walls, frame, ring).inner);
    } catch (const PlanError&) {
      // Off the skull or a hole there: the rings either side (or the nearest) stand in.
    }
  }
  return rings;
}

}  // namespace cranio::planning
