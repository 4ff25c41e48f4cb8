#include "planning/wall_intersector.h"

#include <algorithm>
#include <cmath>

namespace cranio::planning {
namespace {

constexpr double kTwoPi = 2 * M_PI;

// Edge function with a consistent tie rule, so a line through a shared edge or vertex is
// counted by exactly one of the triangles that share it (the rasteriser's "top-left" rule).
bool inside_edge(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p,
                 double* w) {
  *w = (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
  if (*w != 0) return *w > 0;
  const Eigen::Vector2d e = b - a;
  return e.y() < 0 || (e.y() == 0 && e.x() > 0);
}

}  // namespace

WallIntersector::WallIntersector(const geometry::TriangleMesh& mesh, const CylinderFrame& frame,
                                 double radius_mm, double half_depth_mm, int angle_count)
    : mesh_(mesh),
      frame_(frame),
      radius_mm_(radius_mm),
      angle_count_(angle_count),
      bins_(static_cast<size_t>(angle_count)) {
  const double dphi = kTwoPi / angle_count;
  for (const auto& t : mesh.triangles) {
    Tri tri;
    Eigen::Vector2d* q[3] = {&tri.a, &tri.b, &tri.c};
    double* z[3] = {&tri.za, &tri.zb, &tri.zc};
    double zmin = 1e300, zmax = -1e300;
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d r = mesh.vertices_mm[t[k]] - frame.origin_mm;
      *q[k] = {r.dot(frame.u), r.dot(frame.v)};
      *z[k] = r.dot(frame.n);
      zmin = std::min(zmin, *z[k]);
      zmax = std::max(zmax, *z[k]);
      lo = lo.cwiseMin(*q[k]);
      hi = hi.cwiseMax(*q[k]);
    }
    if (zmax < -half_depth_mm || zmin > half_depth_mm) continue;
    // Distance range from the axis to the projected bounding box: skip boxes that stay
    // entirely inside or outside the circle.
    const Eigen::Vector2d nearest = Eigen::Vector2d::Zero().cwiseMax(lo).cwiseMin(hi);
    const double dmin = nearest.norm();
    const double dmax =
        std::max({Eigen::Vector2d(lo.x(), lo.y()).norm(), Eigen::Vector2d(lo.x(), hi.y()).norm(),
                  Eigen::Vector2d(hi.x(), lo.y()).norm(), Eigen::Vector2d(hi.x(), hi.y()).norm()});
    if (dmin > radius_mm || dmax < radius_mm) continue;
    // The φ interval the triangle's box covers on the circle; a box around the axis covers all.
    int j0 = 0, j1 = angle_count - 1;
    if (dmin > 1e-9) {
      const double centre = std::atan2(0.5 * (lo.y() + hi.y()), 0.5 * (lo.x() + hi.x()));
      double half = 0;
      for (const auto& p : {tri.a, tri.b, tri.c}) {
        double d = std::atan2(p.y(), p.x()) - centre;
        d = std::remainder(d, kTwoPi);
        half = std::max(half, std::abs(d));
      }
      j0 = static_cast<int>(std::floor((centre - half) / dphi)) - 1;
      j1 = static_cast<int>(std::ceil((centre + half) / dphi)) + 1;
      if (j1 - j0 >= angle_count) j0 = 0, j1 = angle_count - 1;
    }
    const auto index = static_cast<uint32_t>(tris_.size());
    tris_.push_back(tri);
    for (int j = j0; j <= j1; ++j) {
      int jj = j % angle_count;
      if (jj < 0) jj += angle_count;
      bins_[static_cast<size_t>(jj)].push_back(index);
    }
  }
  candidates_ = tris_.size();
}

double WallIntersector::phi(int j) const {
  return kTwoPi * j / angle_count_;
}

std::vector<WallHit> WallIntersector::hits(int j) const {
  const double phi_j = phi(j);
  const Eigen::Vector2d p(radius_mm_ * std::cos(phi_j), radius_mm_ * std::sin(phi_j));
  std::vector<WallHit> out;
  for (uint32_t i : bins_[static_cast<size_t>(j)]) {
    const Tri& t = tris_[i];
    // Orient the projected triangle counter-clockwise; remember which way it faced.
    Eigen::Vector2d a = t.a, b = t.b, c = t.c;
    double za = t.za, zb = t.zb, zc = t.zc;
    const double area2 = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (area2 == 0) continue;  // seen edge-on: the line grazes it
    const double facing = area2 > 0 ? 1.0 : -1.0;
    if (area2 < 0) {
      std::swap(b, c);
      std::swap(zb, zc);
    }
    double w0, w1, w2;
    if (!inside_edge(b, c, p, &w0) || !inside_edge(c, a, p, &w1) || !inside_edge(a, b, p, &w2))
      continue;
    const double sum = w0 + w1 + w2;
    const double z = (w0 * za + w1 * zb + w2 * zc) / sum;
    out.push_back({z, facing});
  }
  std::sort(out.begin(), out.end(),
            [](const WallHit& x, const WallHit& y) { return x.z_mm > y.z_mm; });
  return out;
}

}  // namespace cranio::planning
