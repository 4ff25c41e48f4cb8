// One slice of a CT volume as an 8-bit image for a viewer: along the volume's own voxel axes
// (the scanner's), named by the patient axis each is closest to for an unrotated scan —
// axial (k fixed), coronal (j fixed), sagittal (i fixed) — in the radiological convention:
// patient left (+x, LPS) to the right of the image, anterior / superior at the top.
//
// The geometry says where every pixel is in the model frame, so a viewer can draw anything
// known in that frame (a plan, the tool) on it: pixel (c, r) is at corner + c·u + r·v, mm.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "geometry/ct_import.h"

namespace cranio::geometry {

enum class SliceAxis { kAxial, kCoronal, kSagittal };

// "axial" | "coronal" | "sagittal"; nullopt for anything else.
std::optional<SliceAxis> parse_slice_axis(const std::string& name);
const char* slice_axis_name(SliceAxis axis);
// How many slices there are along `axis`.
int slice_count(const ScalarVolume& v, SliceAxis axis);

struct VolumeSlice {
  int width = 0, height = 0;
  int stride = 1;  // voxels per pixel (nearest voxel; the image is at most max_px wide/high)
  Eigen::Vector3d corner_mm = Eigen::Vector3d::Zero(), u_mm = Eigen::Vector3d::Zero(),
                  v_mm = Eigen::Vector3d::Zero();
  std::vector<uint8_t> pixels;  // row by row; lo_hu → 0, hi_hu → 255, clamped
};

// `index` in [0, slice_count); max_px ≥ 1; lo_hu < hi_hu. Throws std::invalid_argument naming
// the argument that is out of range.
VolumeSlice slice_volume(const ScalarVolume& v, SliceAxis axis, int index, int max_px, double lo_hu,
                         double hi_hu);

}  // namespace cranio::geometry
