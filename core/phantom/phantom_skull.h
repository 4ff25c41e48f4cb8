// A parametric skull for demos, tests and the simulator's ground truth: a deformed ellipsoidal
// shell whose thickness varies smoothly over the vault, with an outer table, diploë and inner
// table.
//
// Frame (mm): origin at the centre of the cranial cavity, +x anterior (frontal), +y left,
// +z superior (vertex). Surfaces are star-shaped about the origin: along a unit direction d the
// outer surface is at outer_radius_mm(d) and the inner surface at outer_radius_mm(d) -
// thickness_mm(d) (thickness measured radially).
//
// Default thicknesses follow CT measurements (Zwirner 2021, 257 samples, see
// ../shared/data/README.md): frontal 8.0 mm, parietal 7.0, temporal 4.7, occipital 8.0; outer
// table median 2.4 mm, inner table median 1.7 mm, diploë the rest. Total thickness is kept in
// [thickness_min_mm, thickness_max_mm] (default 4–14 mm).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "geometry/triangle_mesh.h"

namespace cranio::phantom {

struct PhantomParams {
  uint64_t seed = 1;
  Eigen::Vector3d semi_axes_mm{92.0, 74.0, 70.0};  // outer surface: 184 × 148 × 140 mm
  double shape_noise_mm = 2.5;                     // amplitude of the smooth random deformation
  double thickness_noise_mm = 1.0;                 // amplitude of smooth random thickness variation
  double frontal_mm = 8.0, parietal_mm = 7.0, temporal_mm = 4.7, occipital_mm = 8.0;
  double thickness_min_mm = 4.0, thickness_max_mm = 14.0;
  double outer_table_mm = 2.4, inner_table_mm = 1.7;
  double min_diploe_mm = 0.6;  // tables shrink proportionally where the bone is thin
  // Perturbations that make a CT plan wrong (the simulator's truth uses them; 0 = none):
  // a thickness bias, and extra smooth thickness noise from its own seed.
  double thickness_bias_mm = 0.0;
  double extra_noise_mm = 0.0;
  uint64_t extra_noise_seed = 0;
  int rings = 120;     // latitude bands of the mesh
  int segments = 240;  // longitude segments of the mesh
};

// Layer thicknesses at one place, outer to inner, summing to total_mm.
struct Layers {
  double total_mm;
  double outer_table_mm;
  double diploe_mm;
  double inner_table_mm;
};

class PhantomSkull {
 public:
  // Throws std::invalid_argument naming a parameter that makes no sense.
  explicit PhantomSkull(PhantomParams params);

  const PhantomParams& params() const { return params_; }
  double outer_radius_mm(const Eigen::Vector3d& direction) const;
  double thickness_mm(const Eigen::Vector3d& direction) const;
  Layers layers(const Eigen::Vector3d& direction) const;
  Eigen::Vector3d outer_point_mm(const Eigen::Vector3d& direction) const;
  Eigen::Vector3d inner_point_mm(const Eigen::Vector3d& direction) const;

  // Closed shell: outer surface with outward normals, inner surface facing the cavity.
  geometry::TriangleMesh mesh() const;

 private:
  struct Bump {
    Eigen::Vector3d centre;
    double amplitude;
  };
  double field(const std::vector<Bump>& bumps, const Eigen::Vector3d& d) const;

  PhantomParams params_;
  std::vector<Bump> shape_bumps_;
  std::vector<Bump> thickness_bumps_;
  std::vector<Bump> extra_bumps_;
};

}  // namespace cranio::phantom
