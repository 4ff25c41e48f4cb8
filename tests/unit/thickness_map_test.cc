// The colour map's thickness: a spherical shell reads its wall everywhere, from either surface
// and with either winding; a surface with nothing behind it reads none.
#include "geometry/thickness_map.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cranio::geometry {
namespace {

// A UV sphere; `inward` flips the winding (the normals point to the centre).
void add_sphere(TriangleMesh& m, double r_mm, bool inward, int rings = 48, int segments = 96,
                bool upper_half_only = false) {
  const auto base = static_cast<uint32_t>(m.vertices_mm.size());
  const int last_ring = upper_half_only ? rings / 2 : rings;
  for (int i = 0; i <= last_ring; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
      m.vertices_mm.emplace_back(r_mm * std::sin(th) * std::cos(ph),
                                 r_mm * std::sin(th) * std::sin(ph), r_mm * std::cos(th));
    }
  const auto at = [&](int i, int j) { return base + uint32_t(i * segments + (j % segments)); };
  for (int i = 0; i < last_ring; ++i)
    for (int j = 0; j < segments; ++j) {
      std::array<uint32_t, 3> a{at(i, j), at(i + 1, j), at(i + 1, j + 1)};
      std::array<uint32_t, 3> b{at(i, j), at(i + 1, j + 1), at(i, j + 1)};
      if (inward) {
        std::swap(a[1], a[2]);
        std::swap(b[1], b[2]);
      }
      // The triangles that would fold onto a pole are left out (their corners coincide).
      if (i + 1 < rings) m.triangles.push_back(a);
      if (i > 0) m.triangles.push_back(b);
    }
}

TEST(ThicknessMap, AShellReadsItsWallFromBothSurfacesWhateverTheWinding) {
  for (const bool inner_inward : {false, true}) {
    TriangleMesh shell;
    add_sphere(shell, 80, false);
    const size_t outer_vertices = shell.vertices_mm.size();
    add_sphere(shell, 73, inner_inward);
    // Flat triangles (a repeated corner), as a CT's isosurface has them.
    const auto n = static_cast<uint32_t>(shell.vertices_mm.size());
    shell.triangles.push_back({0, 0, 1});
    const std::vector<float> t = vertex_thickness_mm(shell);
    ASSERT_EQ(t.size(), shell.vertices_mm.size());
    // The inner sphere's vertices lie on the outer ones' normals: the segments pass through
    // vertices and edges, where a crossing is easiest to miss.
    size_t missed = 0, off = 0;
    for (size_t v = 0; v < n; ++v) {
      if (std::isnan(t[v])) {
        ++missed;
        continue;
      }
      // Flat triangles sit up to R(1 − cos(π/96)) ≈ 0.04 mm inside the sphere.
      off += std::abs(t[v] - 7.0) > 0.1;
    }
    EXPECT_EQ(missed, 0u) << "of " << t.size() << " (" << outer_vertices << " outer)";
    EXPECT_EQ(off, 0u);
  }
}

TEST(ThicknessMap, NothingBehindASurfaceReadsNone) {
  TriangleMesh one;
  add_sphere(one, 80, false, 48, 96, /*upper_half_only=*/true);
  const std::vector<float> t = vertex_thickness_mm(one, 20);
  size_t none = 0;
  for (float x : t) none += std::isnan(x);
  // A hemisphere of radius 80 has no other surface within 20 mm of any vertex (its rim's
  // neighbours are crossed only at the vertex itself).
  EXPECT_EQ(none, t.size());
  EXPECT_TRUE(vertex_thickness_mm(TriangleMesh{}).empty());
}

}  // namespace
}  // namespace cranio::geometry
