// A square slab for planner tests: a top face at z = top_z_mm facing +z and a bottom face at
// z = bottom_z_mm + bottom_slope·x facing −z, each a cells × cells grid over ±half_width_mm
// (no side walls).
#pragma once

#include <cstdint>

#include "geometry/triangle_mesh.h"

namespace cranio::testing {

inline geometry::TriangleMesh slab_mesh(double half_width_mm, int cells, double top_z_mm,
                                        double bottom_z_mm, double bottom_slope = 0) {
  geometry::TriangleMesh m;
  auto add_face = [&](bool top) {
    const auto base = static_cast<uint32_t>(m.vertices_mm.size());
    for (int i = 0; i <= cells; ++i)
      for (int j = 0; j <= cells; ++j) {
        const double x = -half_width_mm + 2 * half_width_mm * i / cells;
        const double y = -half_width_mm + 2 * half_width_mm * j / cells;
        m.vertices_mm.emplace_back(x, y, top ? top_z_mm : bottom_z_mm + bottom_slope * x);
      }
    auto at = [&](int i, int j) { return base + static_cast<uint32_t>(i * (cells + 1) + j); };
    for (int i = 0; i < cells; ++i)
      for (int j = 0; j < cells; ++j) {
        if (top) {
          m.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
          m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
        } else {
          m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
          m.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
        }
      }
  };
  add_face(true);
  add_face(false);
  return m;
}

}  // namespace cranio::testing
