#include "geometry/thickness_map.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <optional>

namespace cranio::geometry {
namespace {

// Exact predicates: a segment through a shared vertex or edge still meets its triangles.
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
using Hit = std::optional<Tree::Intersection_and_primitive_id<K::Segment_3>::Type>;

K::Point_3 point(const Eigen::Vector3d& p) {
  return {p.x(), p.y(), p.z()};
}

// Area-weighted: a sliver triangle does not tilt the normal.
std::vector<Eigen::Vector3d> vertex_normals(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3d> n(mesh.vertices_mm.size(), Eigen::Vector3d::Zero());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices_mm[t[0]];
    const Eigen::Vector3d face = (mesh.vertices_mm[t[1]] - a).cross(mesh.vertices_mm[t[2]] - a);
    for (uint32_t v : t) n[v] += face;
  }
  return n;
}

}  // namespace

std::vector<float> vertex_thickness_mm(const TriangleMesh& mesh, double max_mm) {
  constexpr float kNone = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> out(mesh.vertices_mm.size(), kNone);
  if (mesh.triangles.empty()) return out;
  std::vector<Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    // A CT's isosurface has flat triangles (three collinear corners), which CGAL's
    // segment-triangle intersection asserts against; they bound nothing.
    Triangle tri(point(mesh.vertices_mm[t[0]]), point(mesh.vertices_mm[t[1]]),
                 point(mesh.vertices_mm[t[2]]));
    if (!tri.is_degenerate()) triangles.push_back(tri);
  }
  Tree tree(triangles.cbegin(), triangles.cend());
  tree.build();
  const std::vector<Eigen::Vector3d> normals = vertex_normals(mesh);
  // The vertex's own triangles meet the segment at the vertex itself.
  constexpr double kOwnSurfaceMm = 1e-4;
  std::vector<Hit> hits;
  for (size_t v = 0; v < mesh.vertices_mm.size(); ++v) {
    const double len = normals[v].norm();
    if (!(len > 0)) continue;
    const Eigen::Vector3d n = normals[v] / len, p = mesh.vertices_mm[v];
    hits.clear();
    tree.all_intersections(K::Segment_3(point(p - max_mm * n), point(p + max_mm * n)),
                           std::back_inserter(hits));
    double best = std::numeric_limits<double>::infinity();
    for (const Hit& h : hits) {
      if (!h) continue;
      const auto distance = [&](const K::Point_3& q) {
        return std::abs((Eigen::Vector3d(q.x(), q.y(), q.z()) - p).dot(n));
      };
      const auto consider = [&](double t) {
        if (t > kOwnSurfaceMm) best = std::min(best, t);
      };
      if (const auto* q = boost::get<K::Point_3>(&h->first)) {
        consider(distance(*q));
      } else if (const auto* s = boost::get<K::Segment_3>(&h->first)) {
        // The segment lies in a triangle's plane (rare): its nearer end.
        consider(std::min(distance(s->source()), distance(s->target())));
      }
    }
    if (best <= max_mm) out[v] = static_cast<float>(best);
  }
  return out;
}

}  // namespace cranio::geometry
