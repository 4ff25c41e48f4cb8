// Planner speed on a ~1M-triangle phantom (file parsing excluded), against the way a user
// would extract the same contours with CGAL (an AABB tree of the mesh queried with each wall
// line), and STL parse throughput. Run: build/bench/planner_bench (figures: docs/BENCHMARKS.md)
#include <benchmark/benchmark.h>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <optional>

#include "geometry/mesh_io.h"
#include "phantom/phantom_skull.h"
#include "planning/contours.h"
#include "planning/cylinder_frame.h"
#include "planning/inner_surface.h"
#include "planning/planner.h"
#include "planning/wall_intersector.h"

namespace {

using namespace cranio;

const geometry::TriangleMesh& mesh_1m() {
  static const geometry::TriangleMesh m = [] {
    phantom::PhantomParams p;
    p.rings = 354;  // 2 surfaces × 2 × 708 × 353 ≈ 1.0M triangles
    p.segments = 708;
    return phantom::PhantomSkull(p).mesh();
  }();
  return m;
}

planning::PlanRequest vault_request() {
  phantom::PhantomParams p;
  planning::PlanRequest r;
  r.center_mm = phantom::PhantomSkull(p).outer_point_mm(Eigen::Vector3d(0.2, 0.3, 1).normalized());
  r.axis = planning::outer_normal_near(mesh_1m(), r.center_mm, 5.0);
  r.radius_mm = 12;
  r.depth_per_turn_mm = 0.5;
  return r;
}

// Arg 1: with the ball's clearance (the default since 2026-12-25); 0: the tip on the contour.
void BM_PlanOneMillionTriangles(benchmark::State& state) {
  const auto& mesh = mesh_1m();
  auto req = vault_request();
  req.ball_clearance = state.range(0) != 0;
  size_t waypoints = 0;
  for (auto _ : state) {
    const auto r = planning::plan(mesh, req);
    waypoints = r.main_path.size() + r.aux_path.size();
    benchmark::DoNotOptimize(r.n_turns);
  }
  state.counters["triangles"] = static_cast<double>(mesh.triangles.size());
  state.counters["waypoints"] = static_cast<double>(waypoints);
}
BENCHMARK(BM_PlanOneMillionTriangles)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The contour step alone, ours: filter + bin + 360 line queries.
void BM_ContoursWallIntersector(benchmark::State& state) {
  const auto& mesh = mesh_1m();
  const auto req = vault_request();
  const auto frame = *planning::make_cylinder_frame(req.center_mm, *req.axis, std::nullopt);
  for (auto _ : state) {
    planning::WallIntersector walls(mesh, frame, req.radius_mm, 0.5 * req.depth_mm,
                                    req.samples_per_turn);
    size_t hits = 0;
    for (int j = 0; j < walls.angle_count(); ++j) hits += walls.hits(j).size();
    benchmark::DoNotOptimize(hits);
  }
}
BENCHMARK(BM_ContoursWallIntersector)->Unit(benchmark::kMillisecond);

// The inner surface's continuity search at its worst: the rule's contour jumps (a pocket under
// 100 of 360 lines), so the circular dynamic programme over every line's bone runs runs.
void BM_InnerSurfaceContinuitySearch(benchmark::State& state) {
  std::vector<std::vector<planning::InnerCandidate>> lines(360);
  for (int j = 0; j < 360; ++j)
    lines[j] = j < 100 ? std::vector<planning::InnerCandidate>{{0, -2.4, 0, false},
                                                               {1, -7.0, 1, false},
                                                               {2, -9.5, 2, false}}
                       : std::vector<planning::InnerCandidate>{
                             {0, -2.4, 0, true}, {1, -7.0, 0, false}, {2, -9.5, 1, false}};
  planning::PlanRequest req;
  req.radius_mm = 12;
  const auto bound = planning::step_bound(req);
  for (auto _ : state) benchmark::DoNotOptimize(planning::choose_inner(lines, bound));
}
BENCHMARK(BM_InnerSurfaceContinuitySearch)->Unit(benchmark::kMicrosecond);

// Baseline: the same 360 wall-line intersections with CGAL's AABB tree (build + queries), as
// a user of CGAL would write it.
using K = CGAL::Simple_cartesian<double>;
using Triangles = std::vector<K::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<K, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

size_t cgal_wall_hits(const Tree& tree, const planning::CylinderFrame& frame,
                      const planning::PlanRequest& req) {
  size_t hits = 0;
  std::vector<Tree::Intersection_and_primitive_id<K::Segment_3>::Type> found;
  for (int j = 0; j < req.samples_per_turn; ++j) {
    const double phi = 2 * M_PI * j / req.samples_per_turn;
    const Eigen::Vector3d a = frame.point(phi, req.radius_mm, 0.5 * req.depth_mm);
    const Eigen::Vector3d b = frame.point(phi, req.radius_mm, -0.5 * req.depth_mm);
    const K::Segment_3 seg(K::Point_3(a.x(), a.y(), a.z()), K::Point_3(b.x(), b.y(), b.z()));
    found.clear();
    tree.all_intersections(seg, std::back_inserter(found));
    std::vector<double> z;
    for (const auto& f : found)
      if (const K::Point_3* p = boost::get<K::Point_3>(&f.first))  // CGAL 5.5 uses boost::variant
        z.push_back((Eigen::Vector3d(p->x(), p->y(), p->z()) - frame.origin_mm).dot(frame.n));
    std::sort(z.rbegin(), z.rend());
    hits += z.size();
  }
  return hits;
}

Triangles cgal_triangles(const geometry::TriangleMesh& mesh) {
  Triangles tris;
  tris.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    auto p = [&](int k) {
      const auto& v = mesh.vertices_mm[t[k]];
      return K::Point_3(v.x(), v.y(), v.z());
    };
    tris.emplace_back(p(0), p(1), p(2));
  }
  return tris;
}

void BM_ContoursCgalAabbTree(benchmark::State& state) {
  const auto& mesh = mesh_1m();
  const auto req = vault_request();
  const auto frame = *planning::make_cylinder_frame(req.center_mm, *req.axis, std::nullopt);
  const Triangles tris = cgal_triangles(mesh);
  for (auto _ : state) {
    Tree tree(tris.begin(), tris.end());
    tree.accelerate_distance_queries();
    benchmark::DoNotOptimize(cgal_wall_hits(tree, frame, req));
  }
}
BENCHMARK(BM_ContoursCgalAabbTree)->Unit(benchmark::kMillisecond);

// The baseline's queries alone, with the tree built once (a server could cache it per model).
void BM_ContoursCgalQueriesOnly(benchmark::State& state) {
  const auto& mesh = mesh_1m();
  const auto req = vault_request();
  const auto frame = *planning::make_cylinder_frame(req.center_mm, *req.axis, std::nullopt);
  const Triangles tris = cgal_triangles(mesh);
  Tree tree(tris.begin(), tris.end());
  tree.build();
  for (auto _ : state) benchmark::DoNotOptimize(cgal_wall_hits(tree, frame, req));
}
BENCHMARK(BM_ContoursCgalQueriesOnly)->Unit(benchmark::kMillisecond);

void BM_StlParse(benchmark::State& state) {
  const std::string stl = geometry::write_binary_stl(mesh_1m());
  for (auto _ : state)
    benchmark::DoNotOptimize(geometry::read_mesh(stl, geometry::MeshFormat::kStl));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * stl.size()));
}
BENCHMARK(BM_StlParse)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
