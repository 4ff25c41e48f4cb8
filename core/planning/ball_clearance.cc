#include "planning/ball_clearance.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace cranio::planning {

bool InnerSurfaceRings::below(double rho_mm, const Ring& ring) {
  return rho_mm < ring.rho_mm;
}

void InnerSurfaceRings::add(double rho_mm, std::vector<ContourSample> inner) {
  if (inner.empty()) throw std::invalid_argument("inner surface ring: no samples");
  if (!rings_.empty() && inner.size() != rings_.front().z_mm.size())
    throw std::invalid_argument("inner surface ring: every ring needs the same sample count");
  Ring r{rho_mm, {}};
  r.z_mm.reserve(inner.size());
  for (const auto& s : inner) {
    r.z_mm.push_back(s.z_mm);
    max_z_mm_ = std::max(max_z_mm_, s.z_mm);
  }
  rings_.insert(std::upper_bound(rings_.begin(), rings_.end(), rho_mm, below), std::move(r));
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
  const auto hi = std::upper_bound(rings_.begin(), rings_.end(), rho_mm, below);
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
    if (cz - r >= surface.max_z_mm()) continue;  // the whole ball above the highest sample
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

namespace {

// The triangles whose projection ⟂ n̂ can meet a wall line between radii lo and hi (compacted,
// with their vertices): the rings' intersectors then scan a few thousand triangles instead of
// the whole skull each (18 full scans made a 1M-triangle plan 30× slower).
geometry::TriangleMesh annulus_part(const geometry::TriangleMesh& mesh, const CylinderFrame& frame,
                                    double lo_mm, double hi_mm) {
  std::vector<double> rho(mesh.vertices_mm.size());
  for (size_t i = 0; i < rho.size(); ++i) {
    const Eigen::Vector3d d = mesh.vertices_mm[i] - frame.origin_mm;
    rho[i] = std::hypot(d.dot(frame.u), d.dot(frame.v));
  }
  geometry::TriangleMesh part;
  std::vector<uint32_t> index(mesh.vertices_mm.size(), UINT32_MAX);
  for (const auto& t : mesh.triangles) {
    const double r0 = rho[t[0]], r1 = rho[t[1]], r2 = rho[t[2]];
    // A triangle's projection reaches at most its longest edge inside its nearest vertex.
    if (std::max({r0, r1, r2}) < lo_mm) continue;
    const double nearest = std::min({r0, r1, r2});
    if (nearest > hi_mm) {
      const double edge2 =
          std::max({(mesh.vertices_mm[t[0]] - mesh.vertices_mm[t[1]]).squaredNorm(),
                    (mesh.vertices_mm[t[1]] - mesh.vertices_mm[t[2]]).squaredNorm(),
                    (mesh.vertices_mm[t[2]] - mesh.vertices_mm[t[0]]).squaredNorm()});
      if (nearest - std::sqrt(edge2) > hi_mm) continue;
    }
    std::array<uint32_t, 3> kept{};
    for (int k = 0; k < 3; ++k) {
      uint32_t& j = index[t[size_t(k)]];
      if (j == UINT32_MAX) {
        j = static_cast<uint32_t>(part.vertices_mm.size());
        part.vertices_mm.push_back(mesh.vertices_mm[t[size_t(k)]]);
      }
      kept[size_t(k)] = j;
    }
    part.triangles.push_back(kept);
  }
  return part;
}

}  // namespace

InnerSurfaceRings inner_rings(const geometry::TriangleMesh& mesh, const CylinderFrame& frame,
                              const PlanRequest& req, const Contours& at_radius) {
  InnerSurfaceRings rings;
  rings.add(req.radius_mm, at_radius.inner);
  const double reach = 2 * req.tool_radius_mm + 0.5;
  // Rings every 1 mm: the inner surface under a 4 mm ball is smooth at that scale (a CT's
  // voxels are 0.5–1 mm), and each ring is a contour extraction.
  constexpr double kRingStepMm = 1.0;
  const int steps = static_cast<int>(std::ceil(reach / kRingStepMm));
  const geometry::TriangleMesh part =
      annulus_part(mesh, frame, std::max(0.0, req.radius_mm - kRingStepMm * steps - 1),
                   req.radius_mm + kRingStepMm * steps + 1);
  for (int s = -steps; s <= steps; ++s) {
    const double rho = req.radius_mm + kRingStepMm * s;
    if (s == 0 || rho < 0.5) continue;
    PlanRequest ring = req;
    ring.radius_mm = rho;
    try {
      WallIntersector walls(part, frame, rho, 0.5 * req.depth_mm, req.samples_per_turn);
      rings.add(rho, extract_contours(walls, frame, ring).inner);
    } catch (const PlanError&) {
      // Off the skull or a hole there: the rings either side (or the nearest) stand in.
    }
  }
  return rings;
}

}  // namespace cranio::planning
