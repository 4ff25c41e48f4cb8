// Dexel columns from a CT volume: the simulator's truth built from a real scan instead of the
// phantom. Along each line the volume is sampled (trilinear, 0.1 mm steps); bone is where it
// is above the bone threshold, the tables where it is above the cortical threshold, and the
// density follows the CT value (docs/simulator.md).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <vector>

#include "simulation/bone_dexels.h"

namespace cranio::simulation {

struct CtTruthParams {
  double bone_threshold = 300;      // HU: bone vs soft tissue [C: cortical-bone isosurfaces]
  double cortical_threshold = 800;  // HU: tables vs diploë [A]
  double search_mm = 30;
};

class CtVolume {
 public:
  // Reads a MetaImage (.mha/.mhd) or NIfTI file through VTK. Throws std::runtime_error.
  static CtVolume read(const std::filesystem::path& file);
  // Trilinear value at p (model frame = the volume's origin/spacing frame, mm); 0 outside.
  double value_at(const Eigen::Vector3d& p_mm) const;
  // The column along the line p + t·c.
  Column column(const Eigen::Vector3d& p_mm, const Eigen::Vector3d& c,
                const CtTruthParams& params) const;
  const int* dims() const { return dims_; }

 private:
  int dims_[3] = {0, 0, 0};
  double origin_[3] = {0, 0, 0}, spacing_[3] = {1, 1, 1};
  std::vector<float> voxels_;  // x fastest
};

// Bone density from a CT value: linear between water (0 HU → 1.0 g/cm³) and dense cortical
// bone (1500 HU → 1.9 g/cm³), clamped to [0.3, 2.0] [A: the usual linear HU calibration].
double density_from_hu(double hu);

}  // namespace cranio::simulation
