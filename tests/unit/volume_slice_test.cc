// The viewer's slices: each pixel is where the geometry says it is, in the radiological
// orientation, through the volume's direction cosines, windowed and thinned as asked.
#include "geometry/volume_slice.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

namespace cranio::geometry {
namespace {

// Each voxel holds a value that encodes its own index: i + 7 j + 35 k (HU, below 140).
ScalarVolume indexed_volume(const Eigen::Matrix3d& direction) {
  ScalarVolume v;
  v.dims = {7, 5, 4};
  v.origin_mm = Eigen::Vector3d(-10, 20, 30);
  v.spacing_mm = Eigen::Vector3d(0.5, 0.8, 2.0);
  v.direction = direction;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 7; ++i) v.values.push_back(float(i + 7 * j + 35 * k));
  return v;
}

Eigen::Vector3d voxel_mm(const ScalarVolume& v, int i, int j, int k) {
  return v.origin_mm + v.direction * Eigen::Vector3d(i * v.spacing_mm.x(), j * v.spacing_mm.y(),
                                                     k * v.spacing_mm.z());
}

// Which voxel a pixel shows, read back from its grey value under a 0…255 HU window.
struct Shown {
  int i, j, k;
};
Shown shown(const VolumeSlice& s, int c, int r) {
  const int value = s.pixels[size_t(r * s.width + c)];
  return {value % 7, (value / 7) % 5, value / 35};
}

TEST(VolumeSlice, EveryPixelIsWhereItsGeometrySaysInEachOrientation) {
  const Eigen::Matrix3d oblique = (Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()))
                                      .toRotationMatrix();
  for (const Eigen::Matrix3d& D : {Eigen::Matrix3d::Identity().eval(), oblique}) {
    const ScalarVolume v = indexed_volume(D);
    for (SliceAxis axis : {SliceAxis::kAxial, SliceAxis::kCoronal, SliceAxis::kSagittal}) {
      const int n = slice_count(v, axis);
      const VolumeSlice s = slice_volume(v, axis, n - 2, 100, 0, 255);
      for (int r = 0; r < s.height; ++r)
        for (int c = 0; c < s.width; ++c) {
          const Shown p = shown(s, c, r);
          const Eigen::Vector3d at = s.corner_mm + c * s.u_mm + r * s.v_mm;
          EXPECT_LT((at - voxel_mm(v, p.i, p.j, p.k)).norm(), 1e-9)
              << slice_axis_name(axis) << " pixel " << c << "," << r;
        }
    }
  }
}

TEST(VolumeSlice, RadiologicalOrientationAndSizes) {
  const ScalarVolume v = indexed_volume(Eigen::Matrix3d::Identity());
  const VolumeSlice axial = slice_volume(v, SliceAxis::kAxial, 3, 100, 0, 255);
  EXPECT_EQ(axial.width, 7);
  EXPECT_EQ(axial.height, 5);
  // Columns go to the patient's left (+x), rows posterior (+y): anterior at the top.
  EXPECT_EQ(shown(axial, 1, 0).i, 1);
  EXPECT_EQ(shown(axial, 0, 2).j, 2);
  EXPECT_EQ(shown(axial, 0, 0).k, 3);
  // Coronal and sagittal: superior (the last k) at the top.
  const VolumeSlice coronal = slice_volume(v, SliceAxis::kCoronal, 1, 100, 0, 255);
  EXPECT_EQ(coronal.width, 7);
  EXPECT_EQ(coronal.height, 4);
  EXPECT_EQ(shown(coronal, 0, 0).k, 3);
  EXPECT_EQ(shown(coronal, 0, 3).k, 0);
  EXPECT_EQ(shown(coronal, 0, 0).j, 1);
  const VolumeSlice sagittal = slice_volume(v, SliceAxis::kSagittal, 6, 100, 0, 255);
  EXPECT_EQ(sagittal.width, 5);
  EXPECT_EQ(sagittal.height, 4);
  EXPECT_EQ(shown(sagittal, 4, 0).j, 4);  // posterior to the right
  EXPECT_EQ(shown(sagittal, 0, 0).i, 6);
  EXPECT_GT(axial.v_mm.y(), 0);
  EXPECT_LT(coronal.v_mm.z(), 0);
}

TEST(VolumeSlice, ThinnedToMaxPixelsWindowedAndRefusedByName) {
  const ScalarVolume v = indexed_volume(Eigen::Matrix3d::Identity());
  const VolumeSlice s = slice_volume(v, SliceAxis::kAxial, 0, 3, 0, 255);
  EXPECT_EQ(s.stride, 3);
  EXPECT_EQ(s.width, 3);
  EXPECT_EQ(s.height, 2);
  EXPECT_EQ(shown(s, 1, 1).i, 3);
  EXPECT_EQ(shown(s, 1, 1).j, 3);
  EXPECT_DOUBLE_EQ(s.u_mm.x(), 1.5);
  // A window: below it black, above it white, linear between.
  const VolumeSlice w = slice_volume(v, SliceAxis::kAxial, 2, 100, 70, 80);
  EXPECT_EQ(w.pixels[0], 0);            // 70 HU: the window's low end
  EXPECT_EQ(w.pixels[size_t(5)], 128);  // 75 HU
  EXPECT_EQ(w.pixels.back(), 255);
  ScalarVolume nan = v;
  nan.values[0] = std::nanf("");
  EXPECT_EQ(slice_volume(nan, SliceAxis::kAxial, 0, 100, -10, 10).pixels[0], 0);
  try {
    slice_volume(v, SliceAxis::kCoronal, 5, 100, 0, 255);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "index 5 is outside [0, 5)");
  }
  EXPECT_THROW(slice_volume(v, SliceAxis::kAxial, 0, 0, 0, 255), std::invalid_argument);
  EXPECT_THROW(slice_volume(v, SliceAxis::kAxial, 0, 10, 5, 5), std::invalid_argument);
  EXPECT_FALSE(parse_slice_axis("transverse"));
  EXPECT_EQ(parse_slice_axis("sagittal"), SliceAxis::kSagittal);
}

}  // namespace
}  // namespace cranio::geometry
