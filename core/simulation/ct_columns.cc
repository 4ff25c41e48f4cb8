#include "simulation/ct_columns.h"

#include "geometry/ct_import.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cranio::simulation {

double density_from_hu(double hu) {
  return std::clamp(1.0 + 0.9 * hu / 1500.0, 0.3, 2.0);
}

CtVolume::CtVolume(std::array<int, 3> dims, const Eigen::Vector3d& origin_mm,
                   const Eigen::Vector3d& spacing_mm, const Eigen::Matrix3d& direction,
                   std::vector<float> values)
    : dims_(dims), origin_(origin_mm), spacing_(spacing_mm), voxels_(std::move(values)) {
  for (int k = 0; k < 3; ++k)
    if (dims_[k] < 2 || !(spacing_[k] > 0))
      throw std::invalid_argument("CT truth: dimensions must be >= 2 and spacings > 0");
  if (voxels_.size() != size_t(dims_[0]) * size_t(dims_[1]) * size_t(dims_[2]))
    throw std::invalid_argument("CT truth: the voxel count does not match the dimensions");
  const Eigen::Matrix3d M = direction * spacing_.asDiagonal();
  if (!M.allFinite() || !(std::abs(M.determinant()) > 1e-12))
    throw std::invalid_argument("CT truth: the direction matrix is singular");
  to_index_ = M.inverse();
}

CtVolume CtVolume::read(const std::filesystem::path& file) {
  // The same reader and frame as the model's import (patient frame: a MetaImage's
  // TransformMatrix, NIfTI's sform/qform and rescale), so truth and plan agree.
  const std::string name = file.string();
  geometry::VolumeFormat format;
  if (name.ends_with(".mha") || name.ends_with(".mhd"))
    format = geometry::VolumeFormat::kMetaImage;
  else if (name.ends_with(".nii"))
    format = geometry::VolumeFormat::kNifti;
  else if (name.ends_with(".nii.gz"))
    format = geometry::VolumeFormat::kNiftiGz;
  else
    throw std::runtime_error("CT truth: " + name + " is not .mha, .mhd, .nii or .nii.gz");
  geometry::ScalarVolume v;
  try {
    v = geometry::read_volume(file, format);
  } catch (const std::exception& e) {
    throw std::runtime_error("CT truth: " + name + ": " + e.what());
  }
  return CtVolume(v.dims, v.origin_mm, v.spacing_mm, v.direction, std::move(v.values));
}

double CtVolume::value_at(const Eigen::Vector3d& p) const {
  double f[3];
  int i0[3];
  const Eigen::Vector3d index = to_index_ * (p - origin_);
  for (int k = 0; k < 3; ++k) {
    const double x = index[k];
    if (!(x >= 0 && x <= dims_[k] - 1)) return 0;  // outside, or not a number
    i0[k] = std::min(static_cast<int>(x), dims_[k] - 2);
    f[k] = x - i0[k];
  }
  auto at = [&](int dx, int dy, int dz) {
    const size_t idx =
        (static_cast<size_t>(i0[2] + dz) * dims_[1] + (i0[1] + dy)) * dims_[0] + (i0[0] + dx);
    return static_cast<double>(voxels_[idx]);
  };
  double v = 0;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx)
        v += (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]) *
             at(dx, dy, dz);
  return v;
}

Column CtVolume::column(const Eigen::Vector3d& p, const Eigen::Vector3d& c,
                        const CtTruthParams& q) const {
  Column col{0, 0, 0, 0, false};
  constexpr double kStep = 0.1;
  // From outside inwards: the first sample above the bone threshold is the outer surface; the
  // first one below it after that, the inner. Tables: where the value stays above the
  // cortical threshold next to each surface.
  double t = q.search_mm;
  while (t > -q.search_mm && value_at(p + t * c) < q.bone_threshold) t -= kStep;
  if (t <= -q.search_mm) return col;
  const double outer = t;
  // The bone ends where a gap longer than cavity_gap_mm begins (a pore is inside the skull).
  double inner = outer;
  for (;;) {
    while (t > -q.search_mm && value_at(p + t * c) >= q.bone_threshold) t -= kStep;
    if (t <= -q.search_mm) return col;
    inner = t + kStep;
    double gap = t;
    while (gap > -q.search_mm && inner - gap < q.cavity_gap_mm &&
           value_at(p + gap * c) < q.bone_threshold)
      gap -= kStep;
    if (!(inner - gap < q.cavity_gap_mm) || gap <= -q.search_mm) break;
    t = gap;  // bone again within the gap: still the skull
  }
  if (outer - inner < 2 * kStep) return col;  // a single-sample speck, not bone
  // A table starts within the partial-volume ramp of its surface (the first samples inside
  // the bone threshold are a voxel's blur of bone and soft tissue, below the cortical one).
  constexpr double kRampMm = 1.5;
  double ot = outer;
  while (ot > inner && outer - ot < kRampMm && value_at(p + ot * c) < q.cortical_threshold)
    ot -= kStep;
  if (value_at(p + ot * c) < q.cortical_threshold) ot = outer;  // no cortical value near it
  while (ot > inner && value_at(p + ot * c) >= q.cortical_threshold) ot -= kStep;
  double it = inner;
  while (it < ot && it - inner < kRampMm && value_at(p + it * c) < q.cortical_threshold)
    it += kStep;
  if (value_at(p + it * c) < q.cortical_threshold) it = inner;
  while (it < ot && value_at(p + it * c) >= q.cortical_threshold) it += kStep;
  // No cortical value at all (a thin or blurred scan): split like the median tables do.
  if (ot >= outer - 1e-9) ot = outer - 0.4 * (outer - inner);
  if (it <= inner + 1e-9) it = inner + 0.3 * (outer - inner);
  if (it > ot) it = ot;
  col = {static_cast<float>(outer), static_cast<float>(ot), static_cast<float>(it),
         static_cast<float>(inner), true};
  return col;
}

}  // namespace cranio::simulation
