// An indexed triangle mesh in millimetres (model frame), plus its quality statistics.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace cranio::geometry {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices_mm;
  std::vector<std::array<uint32_t, 3>> triangles;

  size_t vertex_count() const { return vertices_mm.size(); }
  size_t triangle_count() const { return triangles.size(); }
};

struct BoundingBox {
  Eigen::Vector3d min_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d extent_mm() const { return max_mm - min_mm; }
};

BoundingBox bounding_box(const TriangleMesh& mesh);

// Topology as a CT export has it: open, non-manifold, in several pieces.
struct MeshStats {
  uint64_t vertices = 0;
  uint64_t triangles = 0;
  BoundingBox bbox;
  uint64_t open_edges = 0;            // used by exactly one triangle
  uint64_t non_manifold_edges = 0;    // used by three or more
  uint64_t components = 0;            // connected through shared vertices
  uint64_t degenerate_triangles = 0;  // repeated vertex index or zero area
  double surface_area_mm2 = 0;
};

MeshStats compute_stats(const TriangleMesh& mesh);

// Applies p -> scale * p (unit conversion) in place.
void scale(TriangleMesh& mesh, double factor);

}  // namespace cranio::geometry
