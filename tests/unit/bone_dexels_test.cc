// Material removal in the dexel bone model: conservation, layer mix, exact breakthrough.
#include "simulation/bone_dexels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "phantom/phantom_skull.h"
#include "simulation/phantom_columns.h"

namespace cranio::simulation {
namespace {

// A flat slab: outer surface z = 0, 2.4 mm outer table, 1.7 mm inner table, 6 mm total.
Column slab(const Eigen::Vector3d&) {
  return {0.0f, -2.4f, -4.3f, -6.0f, true};
}

struct LayerDensity : DensityField {
  double at(const Eigen::Vector3d&, Layer layer) const override {
    return layer == Layer::kCancellous ? 0.6 : 1.85;
  }
};

DexelGridSpec grid(double spacing = 0.05) {
  DexelGridSpec g;
  g.origin_mm = Eigen::Vector3d::Zero();
  g.a = Eigen::Vector3d::UnitX();
  g.b = Eigen::Vector3d::UnitY();
  g.c = Eigen::Vector3d::UnitZ();
  g.half_width_mm = 6;
  g.spacing_mm = spacing;
  return g;
}

double cap_volume(double r, double h) {
  return M_PI * h * h * (3 * r - h) / 3;
}

TEST(BoneDexels, NoRemovalInAir) {
  BoneDexels bone(grid(), slab);
  const auto e = bone.remove_ball({0, 0, 2.5}, 2.0, LayerDensity{});
  EXPECT_EQ(e.removed_mm3, 0);
  EXPECT_EQ(e.contact_area_mm2, 0);
  EXPECT_FALSE(e.exposed_dura);
}

TEST(BoneDexels, RemovedVolumeIsTheSphericalCapAndIsNotRemovedTwice) {
  BoneDexels bone(grid(), slab);
  const double r = 2.0, depth = 1.0;  // ball's lowest point 1 mm into the outer table
  const auto e = bone.remove_ball({0, 0, r - depth}, r, LayerDensity{});
  EXPECT_NEAR(e.removed_mm3, cap_volume(r, depth), 0.02 * cap_volume(r, depth));
  EXPECT_NEAR(e.removed_by_layer_mm3[1], e.removed_mm3, 1e-9);  // all outer cortical
  EXPECT_NEAR(e.mean_density_g_cm3, 1.85, 1e-9);
  const auto again = bone.remove_ball({0, 0, r - depth}, r, LayerDensity{});
  EXPECT_EQ(again.removed_mm3, 0) << "the same material cannot be removed twice";
  EXPECT_NEAR(bone.remaining_mm({0, 0, 0}), 6.0 - depth, 1e-5);
  EXPECT_NEAR(bone.total_removed_mm3(), e.removed_mm3, 1e-12);
}

TEST(BoneDexels, LayerMixFollowsDepthAndDensityDiffers) {
  BoneDexels bone(grid(), slab);
  const auto e = bone.remove_ball({0, 0, 2.0 - 3.5}, 2.0, LayerDensity{});  // lowest point at -3.5
  EXPECT_GT(e.removed_by_layer_mm3[1], 0);
  EXPECT_GT(e.removed_by_layer_mm3[2], 0);
  EXPECT_EQ(e.removed_by_layer_mm3[3], 0);
  EXPECT_LT(e.mean_density_g_cm3, 1.85);
  EXPECT_GT(e.mean_density_g_cm3, 0.6);
  EXPECT_EQ(bone.layer_at({0, 0, -5.0}), Layer::kInnerCortical);
  EXPECT_EQ(bone.layer_at({0, 0, -4.0}), Layer::kCancellous);
  EXPECT_EQ(bone.layer_at({0, 0, -1.0}), Layer::kAir);  // removed
  EXPECT_EQ(bone.layer_at({3, 3, -1.0}), Layer::kOuterCortical);
}

TEST(BoneDexels, DuraIsExposedExactlyWhenTheBallPassesTheInnerSurface) {
  BoneDexels bone(grid(), slab);
  const double r = 2.0, step = 0.01;
  double lowest = 0.5;
  int steps = 0;
  while (lowest > -8) {
    const auto e = bone.remove_ball({0, 0, lowest + r}, r, LayerDensity{});
    if (e.exposed_dura) {
      EXPECT_LE(lowest, -6.0 + 1e-6);
      EXPECT_GT(lowest + step, -6.0 - 1e-6) << "exposed later than the first step through";
      EXPECT_NEAR(e.max_penetration_mm, -6.0 - lowest, 1e-5);
      break;
    }
    lowest -= step;
    ++steps;
  }
  EXPECT_TRUE(bone.dura_exposed());
  EXPECT_NEAR(bone.remaining_mm({0, 0, 0}), 0.0, 1e-6);
  EXPECT_GT(steps, 600);
}

TEST(BoneDexels, SidewaysCutSplitsNothingAndKeepsTheFloor) {
  BoneDexels bone(grid(), slab);
  for (double x = -3; x <= 3; x += 0.1) bone.remove_ball({x, 0, 2.0 - 1.0}, 2.0, LayerDensity{});
  // A groove 1 mm deep: the floor under its centre line keeps 5 mm.
  EXPECT_NEAR(bone.remaining_mm({0, 0, 0}), 5.0, 1e-5);
  EXPECT_NEAR(bone.remaining_mm({0, 5, 0}), 6.0, 1e-6);
  EXPECT_FALSE(bone.dura_exposed());
}

// A diploë whose density changes along the line and sideways, like the simulator's waves; the
// tables uniform, as the phantom's (the fast path takes them from uniform_g_cm3).
struct WavyDensity : DensityField {
  double uniform_g_cm3(Layer layer) const override {
    return layer == Layer::kCancellous ? std::numeric_limits<double>::quiet_NaN() : 1.85;
  }
  double at(const Eigen::Vector3d& p, Layer layer) const override {
    if (layer != Layer::kCancellous) return 1.85;
    return 0.6 * (1 + 0.15 * std::sin(3.0 * p.z() + 1.0)) * (1 + 0.1 * std::sin(2.0 * p.x()));
  }
};

// The slab with a foramen: lines near (1.5, −1) miss the bone.
Column slab_with_hole(const Eigen::Vector3d& p) {
  if (Eigen::Vector2d(p.x() - 1.5, p.y() + 1.0).norm() < 0.6) return {0, 0, 0, 0, false};
  return slab(p);
}

// The fast path (lines out of reach skipped, the top of an interval cut in place, a one-layer
// sliver as one piece, the density sampled per 0.02 mm cell) against the reference path (the
// code before: every line of the square round the ball, the general split) on the same ball
// motion: a spiral groove that deepens, crosses itself and a foramen, plunges through the inner
// surface and goes back over cut bone. The cut must be the same bit for bit.
void expect_same_cut(double spacing_mm, double dt) {
  auto g = grid(spacing_mm);
  g.origin_mm = {0.3, -0.2, 0.1};
  g.a = Eigen::Vector3d(1, 0.2, 0).normalized();
  g.c = Eigen::Vector3d(0.1, 0, 1).normalized();
  g.b = g.c.cross(g.a).normalized();
  BoneDexels fast(g, slab_with_hole), reference(g, slab_with_hole);
  reference.set_reference_path(true);
  const WavyDensity density;
  const double r = 2.0;
  int steps = 0, cutting = 0;
  double worst_density = 0;
  for (double t = 0; t < 40; t += dt, ++steps) {
    const double radius = 3.0 - 0.05 * t, phi = 1.3 * t;
    // Down 0.2 mm a turn, then a plunge through the inner surface at z = −6.
    const double lowest = t < 30 ? 0.3 - 0.03 * t : -0.6 - 0.6 * (t - 30);
    const Eigen::Vector3d centre(radius * std::cos(phi), radius * std::sin(phi), lowest + r);
    const auto a = fast.remove_ball(centre, r, density);
    const auto b = reference.remove_ball(centre, r, density);
    ASSERT_EQ(a.removed_mm3, b.removed_mm3) << "step " << steps;
    for (size_t k = 0; k < 4; ++k) ASSERT_EQ(a.removed_by_layer_mm3[k], b.removed_by_layer_mm3[k]);
    ASSERT_EQ(a.contact_area_mm2, b.contact_area_mm2);
    ASSERT_EQ(a.exposed_dura, b.exposed_dura);
    ASSERT_EQ(a.max_penetration_mm, b.max_penetration_mm);
    if (b.removed_mm3 > 1e-4) {
      ++cutting;
      worst_density =
          std::max(worst_density,
                   std::abs(a.mean_density_g_cm3 - b.mean_density_g_cm3) / b.mean_density_g_cm3);
    }
  }
  EXPECT_GT(cutting, 5000);
  EXPECT_TRUE(reference.dura_exposed());
  EXPECT_GT(reference.max_penetration_mm(), 0.5);
  // 0.01 mm from the cell centre at most, on a field changing 0.27 /mm: under 0.5 %.
  EXPECT_LT(worst_density, 0.005);
  // Every line's bone, and the layer at depths through it (the intervals, not only their sum).
  for (double x = -5.5; x <= 5.5; x += spacing_mm)
    for (double y = -5.5; y <= 5.5; y += spacing_mm) {
      const Eigen::Vector3d p = g.origin_mm + x * g.a + y * g.b;
      ASSERT_EQ(fast.remaining_mm(p), reference.remaining_mm(p)) << x << ", " << y;
      for (double z = 0.2; z > -6.5; z -= 0.37)
        ASSERT_EQ(fast.layer_at(p + z * g.c), reference.layer_at(p + z * g.c)) << x << ", " << y;
    }
}

TEST(BoneDexels, TheFastPathCutsExactlyWhatTheReferenceCuts) {
  expect_same_cut(0.1, 0.002);
}

// 0.04 mm lines: a row under the ball spans two of the scan's 64-line chunks.
TEST(BoneDexels, TheFastPathCutsExactlyWhatTheReferenceCutsOnAFinerGrid) {
  expect_same_cut(0.04, 0.004);
}

TEST(PhantomColumns, MatchThePhantomsThicknessAndLayers) {
  phantom::PhantomParams p;
  p.seed = 4;
  const phantom::PhantomSkull skull(p);
  const Eigen::Vector3d d = Eigen::Vector3d(0.1, 0.2, 1).normalized();
  const Eigen::Vector3d surface = skull.outer_point_mm(d);
  const Column c = phantom_column(skull, surface, d);
  ASSERT_TRUE(c.bone);
  EXPECT_NEAR(c.z_outer, 0.0, 1e-4);  // the line starts on the outer surface
  EXPECT_NEAR(c.z_outer - c.z_inner, skull.thickness_mm(d), 0.05);
  const auto layers = skull.layers(d);
  EXPECT_NEAR(c.z_outer - c.z_outer_table, layers.outer_table_mm, 0.05);
  EXPECT_NEAR(c.z_inner_table - c.z_inner, layers.inner_table_mm, 0.05);
  // A line that misses the skull.
  EXPECT_FALSE(phantom_column(skull, surface + 300 * Eigen::Vector3d::UnitX(), d).bone);
}

}  // namespace
}  // namespace cranio::simulation
