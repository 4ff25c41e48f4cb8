// Intersections of the cylinder's wall lines with a mesh.
//
// Every wall line is parallel to the axis n̂ and passes through o + R(cos φ u + sin φ v). In
// the plane ⟂ n̂ all lines lie on one circle, so only triangles whose projection comes near
// that circle can be hit: one pass keeps those and bins them by the φ range they cover; each
// line then tests only its bin. Cost is one pass over the mesh plus a few hundred triangles
// per line, instead of a spatial tree over the whole skull (see bench/planner_bench.cc).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "geometry/triangle_mesh.h"
#include "planning/cylinder_frame.h"

namespace cranio::planning {

struct WallHit {
  double z_mm;    // position along n̂ measured from o
  double facing;  // sign of (triangle normal · n̂): > 0 the surface faces +n̂ (outwards)
};

class WallIntersector {
 public:
  // Prepares `angle_count` wall lines at φ_j = 2πj/angle_count on the circle of radius
  // `radius_mm`, keeping triangles within |z| <= half_depth_mm of o.
  WallIntersector(const geometry::TriangleMesh& mesh, const CylinderFrame& frame, double radius_mm,
                  double half_depth_mm, int angle_count);

  // All crossings of line j, sorted by descending z (from outside the skull inwards).
  std::vector<WallHit> hits(int j) const;
  int angle_count() const { return angle_count_; }
  double phi(int j) const;
  size_t candidate_triangles() const { return candidates_; }

 private:
  struct Tri {
    Eigen::Vector2d a, b, c;  // (u, v) projections
    double za, zb, zc;        // n̂ coordinates
  };
  const geometry::TriangleMesh& mesh_;
  CylinderFrame frame_;
  double radius_mm_;
  int angle_count_;
  std::vector<Tri> tris_;
  std::vector<std::vector<uint32_t>> bins_;  // per line: indices into tris_
  size_t candidates_ = 0;
};

}  // namespace cranio::planning
