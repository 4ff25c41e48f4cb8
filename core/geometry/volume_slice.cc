#include "geometry/volume_slice.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cranio::geometry {

std::optional<SliceAxis> parse_slice_axis(const std::string& name) {
  if (name == "axial") return SliceAxis::kAxial;
  if (name == "coronal") return SliceAxis::kCoronal;
  if (name == "sagittal") return SliceAxis::kSagittal;
  return std::nullopt;
}

const char* slice_axis_name(SliceAxis axis) {
  switch (axis) {
    case SliceAxis::kAxial:
      return "axial";
    case SliceAxis::kCoronal:
      return "coronal";
    case SliceAxis::kSagittal:
      return "sagittal";
  }
  return "?";
}

int slice_count(const ScalarVolume& v, SliceAxis axis) {
  return v.dims[axis == SliceAxis::kAxial ? 2 : axis == SliceAxis::kCoronal ? 1 : 0];
}

VolumeSlice slice_volume(const ScalarVolume& v, SliceAxis axis, int index, int max_px, double lo_hu,
                         double hi_hu) {
  const int count = slice_count(v, axis);
  if (index < 0 || index >= count)
    throw std::invalid_argument("index " + std::to_string(index) + " is outside [0, " +
                                std::to_string(count) + ")");
  if (max_px < 1) throw std::invalid_argument("max_px must be at least 1");
  if (!(lo_hu < hi_hu)) throw std::invalid_argument("the window's low end must be below its high");
  // Image columns run along voxel axis `col`, rows along `row` (reversed for k: superior up).
  const int fixed = axis == SliceAxis::kAxial ? 2 : axis == SliceAxis::kCoronal ? 1 : 0;
  const int col = axis == SliceAxis::kSagittal ? 1 : 0;
  const int row = axis == SliceAxis::kAxial ? 1 : 2;
  const bool row_reversed = row == 2;
  const int n_col = v.dims[size_t(col)], n_row = v.dims[size_t(row)];
  VolumeSlice s;
  s.stride = std::max(1, (std::max(n_col, n_row) + max_px - 1) / max_px);
  s.width = (n_col + s.stride - 1) / s.stride;
  s.height = (n_row + s.stride - 1) / s.stride;
  const auto voxel_at = [&](const std::array<int, 3>& ijk) -> Eigen::Vector3d {
    return v.origin_mm + v.direction * Eigen::Vector3d(ijk[0] * v.spacing_mm.x(),
                                                       ijk[1] * v.spacing_mm.y(),
                                                       ijk[2] * v.spacing_mm.z());
  };
  std::array<int, 3> first{0, 0, 0};
  first[size_t(fixed)] = index;
  first[size_t(row)] = row_reversed ? n_row - 1 : 0;
  s.corner_mm = voxel_at(first);
  Eigen::Vector3d step_col = Eigen::Vector3d::Zero(), step_row = Eigen::Vector3d::Zero();
  step_col[col] = v.spacing_mm[col] * s.stride;
  step_row[row] = v.spacing_mm[row] * s.stride * (row_reversed ? -1 : 1);
  s.u_mm = v.direction * step_col;
  s.v_mm = v.direction * step_row;

  const size_t nx = size_t(v.dims[0]), nxy = nx * size_t(v.dims[1]);
  const double scale = 255.0 / (hi_hu - lo_hu);
  s.pixels.resize(size_t(s.width) * size_t(s.height));
  std::array<int, 3> ijk = first;
  for (int r = 0; r < s.height; ++r) {
    ijk[size_t(row)] = row_reversed ? n_row - 1 - r * s.stride : r * s.stride;
    for (int c = 0; c < s.width; ++c) {
      ijk[size_t(col)] = c * s.stride;
      const float hu = v.values[size_t(ijk[0]) + size_t(ijk[1]) * nx + size_t(ijk[2]) * nxy];
      // A NaN voxel (a float NIfTI may hold them) is drawn black.
      const double g = std::isnan(hu) ? 0.0 : std::clamp((double(hu) - lo_hu) * scale, 0.0, 255.0);
      s.pixels[size_t(r) * size_t(s.width) + size_t(c)] = static_cast<uint8_t>(std::lround(g));
    }
  }
  return s;
}

}  // namespace cranio::geometry
