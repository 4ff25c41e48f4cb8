#include "geometry/triangle_mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <utility>

namespace cranio::geometry {

BoundingBox bounding_box(const TriangleMesh& mesh) {
  BoundingBox box;
  if (mesh.vertices_mm.empty()) return box;
  box.min_mm = box.max_mm = mesh.vertices_mm.front();
  for (const auto& p : mesh.vertices_mm) {
    box.min_mm = box.min_mm.cwiseMin(p);
    box.max_mm = box.max_mm.cwiseMax(p);
  }
  return box;
}

namespace {

// Union-find over vertex indices, for connected components.
class DisjointSets {
 public:
  explicit DisjointSets(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void unite(uint32_t a, uint32_t b) { parent_[find(a)] = find(b); }

 private:
  std::vector<uint32_t> parent_;
};

}  // namespace

MeshStats compute_stats(const TriangleMesh& mesh) {
  MeshStats s;
  s.vertices = mesh.vertex_count();
  s.triangles = mesh.triangle_count();
  s.bbox = bounding_box(mesh);
  // Edges as sorted (min, max) pairs; sorting a flat array beats a hash map at 1M+ triangles.
  std::vector<uint64_t> edges;
  edges.reserve(3 * mesh.triangles.size());
  DisjointSets sets(mesh.vertices_mm.size());
  for (const auto& t : mesh.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++s.degenerate_triangles;
      continue;
    }
    const Eigen::Vector3d& a = mesh.vertices_mm[t[0]];
    const double area = 0.5 * (mesh.vertices_mm[t[1]] - a).cross(mesh.vertices_mm[t[2]] - a).norm();
    if (area <= 1e-12) ++s.degenerate_triangles;
    s.surface_area_mm2 += area;
    for (int k = 0; k < 3; ++k) {
      uint32_t i = t[k], j = t[(k + 1) % 3];
      if (i > j) std::swap(i, j);
      edges.push_back((static_cast<uint64_t>(i) << 32) | j);
    }
    sets.unite(t[0], t[1]);
    sets.unite(t[1], t[2]);
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    const size_t uses = j - i;
    if (uses == 1) ++s.open_edges;
    if (uses >= 3) ++s.non_manifold_edges;
    i = j;
  }
  std::vector<char> used(mesh.vertices_mm.size(), 0);
  for (const auto& t : mesh.triangles)
    for (uint32_t v : t) used[v] = 1;
  std::vector<char> root_seen(mesh.vertices_mm.size(), 0);
  for (uint32_t v = 0; v < used.size(); ++v) {
    if (!used[v]) continue;
    const uint32_t r = sets.find(v);
    if (!root_seen[r]) {
      root_seen[r] = 1;
      ++s.components;
    }
  }
  return s;
}

void scale(TriangleMesh& mesh, double factor) {
  for (auto& p : mesh.vertices_mm) p *= factor;
}

}  // namespace cranio::geometry
