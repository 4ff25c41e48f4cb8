// The bone thickness at every vertex of a skull mesh that has both surfaces (a CT's
// isosurface, a two-surface phantom or export), for the surgeon's colour map.
//
// Along the vertex normal, either way, the nearest other crossing of the mesh: from the outer
// surface that is the inner one and back, so both surfaces show their bone's thickness and the
// winding of the triangles does not matter. Where nothing is crossed within max_mm (an open
// edge, the foramen magnum, a mesh with one surface) the value is NaN. A pore inside the diploë
// that the isosurface shows as a closed surface is crossed too: there the map shows the
// distance to the pore, as a CT viewer's thickness tool would.
#pragma once

#include <vector>

#include "geometry/triangle_mesh.h"

namespace cranio::geometry {

// One value per vertex of `mesh` (mm, NaN where none). A CGAL AABB tree over all triangles,
// one segment query of ±max_mm per vertex.
std::vector<float> vertex_thickness_mm(const TriangleMesh& mesh, double max_mm = 20.0);

}  // namespace cranio::geometry
