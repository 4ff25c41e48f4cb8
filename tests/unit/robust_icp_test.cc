// The fine stage on anatomical skulls: the real outer surface (meshes/skull-outer.obj in the
// template's mm frame) and seeded anatomical phantoms, seen by a simulated 1280×960 depth
// camera 600 mm away, from guesses up to 15 mm / 15° off (rotated about the window).
#include "registration/robust_icp.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "plot/scatter_plot.h"
#include "registration/model_registration.h"
#include "registration/skull_views.h"

namespace cranio::registration {
namespace {

const char* kMesh = CRANIO_SHARED_DATA "/meshes/skull-outer.obj";

TEST(SurfaceModel, NearestHonoursItsRadiusAndPointsGetPlaneNormals) {
  Cloud plane;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) plane.emplace_back(i, j, 5);
  const auto m = SurfaceModel::from_points(plane);
  ASSERT_EQ(m->size(), 400u);
  for (size_t i = 0; i < m->size(); ++i) ASSERT_NEAR(std::abs(m->normal(i).z()), 1.0, 1e-4) << i;
  uint32_t idx = 0;
  float d2 = 0;
  EXPECT_TRUE(m->nearest(Eigen::Vector3f(3.2f, 4.1f, 6.0f), 1.5f, &idx, &d2));
  EXPECT_TRUE(m->point(idx).isApprox(Eigen::Vector3f(3, 4, 5)));
  EXPECT_NEAR(d2, 0.04f + 0.01f + 1.0f, 1e-4);
  EXPECT_FALSE(m->nearest(Eigen::Vector3f(3.2f, 4.1f, 7.0f), 1.5f, &idx, &d2))
      << "2 mm away is beyond a 1.5 mm radius";
  // A mesh's samples carry their triangle's normal.
  geometry::TriangleMesh tri;
  tri.vertices_mm = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}};
  tri.triangles = {{0, 1, 2}};
  const auto t = SurfaceModel::from_mesh(tri, 1.0);
  EXPECT_NEAR(double(t->size()), 50, 2);
  EXPECT_TRUE(t->normal(0).isApprox(Eigen::Vector3f::UnitZ()));
}

// The closest-point grid answers a point no farther from the query than the exact nearest
// plus a cell's diagonal, nothing outside its band, and the ids it was given.
TEST(NearestGrid, AnswersNearlyTheNearestWithinItsBandAndNothingBeyond) {
  std::vector<Eigen::Vector3f> points;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> u(-20, 20);
  for (int i = 0; i < 2000; ++i) points.emplace_back(u(rng), u(rng), 0.1f * u(rng));
  const NearestGrid grid(points, 1.0f, 4.0f);
  EXPECT_NEAR(grid.reach_mm(), 3.134f, 1e-3f);
  int checked = 0;
  for (int k = 0; k < 3000; ++k) {
    const Eigen::Vector3f q(u(rng), u(rng), 0.15f * u(rng));
    float best = 1e9f;
    for (const auto& p : points) best = std::min(best, (p - q).norm());
    const uint32_t i = grid.lookup(q);
    if (best <= grid.reach_mm()) {
      ASSERT_NE(i, NearestGrid::kNone) << "a point " << best << " mm away, inside the reach";
      EXPECT_LE((points[i] - q).norm(), best + 1.733f) << k;
      ++checked;
    }
  }
  EXPECT_GT(checked, 2000);
  EXPECT_EQ(grid.lookup(Eigen::Vector3f(0, 0, 30)), NearestGrid::kNone) << "26 mm off the band";
  EXPECT_EQ(grid.lookup(Eigen::Vector3f(-500, 0, 0)), NearestGrid::kNone) << "outside the box";
  const std::vector<uint32_t> ids(points.size(), 77);
  const NearestGrid remapped(points, 1.0f, 4.0f, &ids);
  EXPECT_EQ(remapped.lookup(points[3]), 77u);
  EXPECT_THROW(NearestGrid(points, 1.0f, 0.5f), std::invalid_argument);
}

// The campaign's figures: one circle per finite point (clamped into the frame), a legend entry
// per series, reference lines; a log axis over a non-positive range is refused.
TEST(ScatterPlot, DrawsEveryPointItsLegendAndItsReferenceLines) {
  plot::ScatterOptions o;
  o.log_x = o.log_y = true;
  o.x_min = o.y_min = 0.01, o.x_max = o.y_max = 100;
  o.diagonals = {{1.0, "estimate = true"}};
  o.horizontals = {{2.0, "2 mm"}};
  const std::string svg =
      plot::scatter_svg({{"real", "#1f77b4", {{0.1, 0.2}, {1e6, 1e-6}, {std::nan(""), 1}}},
                         {"vault <dome>", "#f80", {{5, 3}}}},
                        o);
  size_t circles = 0;
  for (size_t at = svg.find("<circle"); at != std::string::npos; at = svg.find("<circle", at + 1))
    ++circles;
  EXPECT_EQ(circles, 3u + 2u) << "three finite points and two legend markers";
  EXPECT_NE(svg.find("vault &lt;dome&gt; (1)"), std::string::npos);
  EXPECT_NE(svg.find("estimate = true"), std::string::npos);
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  o.x_min = 0;
  EXPECT_THROW(plot::scatter_svg({}, o), std::invalid_argument);
}

TEST(RobustIcp, VoxelGridKeepsOnePointPerCellAtItsMean) {
  const Cloud c = {{0.1, 0.1, 0.1}, {0.3, 0.3, 0.3}, {5.1, 0, 0}, {-0.5, 0, 0}};
  const Cloud g = voxel_grid(c, 1.0);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_TRUE(g[0].isApprox(Eigen::Vector3d(0.2, 0.2, 0.2)));
  EXPECT_TRUE(g[2].isApprox(Eigen::Vector3d(-0.5, 0, 0)));
}

// A regression guard, not the statistics (cranio-registration-eval and docs/registration.md
// hold those): fixed views of the real skull and of two anatomical phantoms (face in view)
// and of one phantom's vault alone, from guesses up to 15 mm / 15° about the window.
TEST(RobustIcp, FromFifteenMillimetresAndDegreesOnAnatomicalSkulls) {
  const std::vector<SkullScene> scenes = {real_skull_scene(kMesh), anatomical_scene(kMesh, 11),
                                          anatomical_scene(kMesh, 12), vault_scene(kMesh, 13)};
  std::mt19937_64 rng(4242);
  int total = 0, good = 0;
  double worst_mm = 0;
  for (const auto& s : scenes) {
    const auto model = SurfaceModel::from_mesh(*s.mesh, 1.0);
    for (int k = 0; k < 3; ++k) {
      const SkullView v = draw_view(s, hd_depth_camera(), {}, rng);
      const Eigen::Isometry3d truth = v.T_camera_model.inverse();
      const Eigen::Isometry3d guess = perturbed_about(truth, v.window_mm, 15, 15, rng);
      const auto r = robust_icp(*model, v.cloud_mm, guess, {});
      const double e = error_at_mm(r.T_target_source, truth, v.window_mm);
      ++total;
      good += e <= 0.5;
      if (s.kind != "vault") {
        EXPECT_LE(e, 0.5) << s.name << " view " << k;
        worst_mm = std::max(worst_mm, e);
      }
      std::printf("%s guess %.1f mm → %.2f mm (%d stages, %d iterations, %zu pairs)\n",
                  s.name.c_str(), error_at_mm(guess, truth, v.window_mm), e, r.stages, r.iterations,
                  r.pairs);
    }
  }
  EXPECT_GE(good, total - 2) << "worst with the face in view " << worst_mm << " mm";
}

// The route's whole path on the real skull: the robust fine stage, the TRE estimate covering
// the true error, acceptable; and the restarts' spread staying small where the face pins the
// pose (no probes: the observability is high).
TEST(ModelRegistration, TheRealSkullIsAcceptableAndItsTreCoversTheError) {
  const auto scene = real_skull_scene(kMesh);
  const auto model = SurfaceModel::from_mesh(*scene.mesh, 1.0);
  std::mt19937_64 rng(960001);
  int covered = 0;
  for (int k = 0; k < 4; ++k) {
    const SkullView v = draw_view(scene, hd_depth_camera(), {}, rng);
    const Eigen::Isometry3d truth = v.T_camera_model.inverse();
    ModelRegistrationOptions o;
    o.base.fine_method = "robust";
    o.base.initial = perturbed_about(truth, v.window_mm, 12, 12, rng);
    o.base.tre_point_mm = v.window_mm;
    const auto r = register_to_model(*model, v.cloud_mm, o);
    const double e = error_at_mm(r.T_target_source, truth, v.window_mm);
    EXPECT_LE(e, 0.5) << k;
    EXPECT_FALSE(r.degenerate);
    EXPECT_EQ(r.basin_probes, 0) << "observability " << r.observability;
    EXPECT_LT(r.tre_mm, 1.0);
    // The estimate aims at covering 90 % of views (cranio-registration-eval measures it over
    // hundreds): here, a miss is by little.
    EXPECT_LE(e, 1.5 * r.tre_mm) << k;
    covered += e <= r.tre_mm;
    std::printf("real skull view %d: %.3f mm off, TRE %.3f mm (covariance %.3f, spread %.3f)\n", k,
                e, r.tre_mm, r.tre_covariance_mm, r.tre_spread_mm);
    EXPECT_EQ(r.fine_method, "robust");
    EXPECT_GT(r.fine_iterations, 0);
  }
  EXPECT_GE(covered, 2);
  ModelRegistrationOptions pcl;
  pcl.base.fine_method = "gicp";
  try {
    register_to_model(*model, Cloud(100, Eigen::Vector3d::Zero()), pcl);
    ADD_FAILURE() << "a PCL method is register_surface's";
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.details()["field"], "fine_method");
  }
}

// No guess, no landmarks: the rotation search finds an anatomical phantom's pose (face in
// view) from its camera view alone, and register_to_model goes on from it.
TEST(ModelRegistration, TheRotationSearchFindsAnAnatomicalSkullWithoutAGuess) {
  const auto scene = anatomical_scene(kMesh, 21);
  const auto model = SurfaceModel::from_mesh(*scene.mesh, 1.0);
  std::mt19937_64 rng(961002);
  for (int k = 0; k < 2; ++k) {
    const SkullView v = draw_view(scene, hd_depth_camera(), {}, rng);
    ModelRegistrationOptions o;
    o.base.fine_method = "robust";
    o.base.tre_point_mm = v.window_mm;
    const auto r = register_to_model(*model, v.cloud_mm, o);
    EXPECT_EQ(r.coarse_method, "rotation_search");
    const double e = error_at_mm(r.T_target_source, v.T_camera_model.inverse(), v.window_mm);
    EXPECT_LE(e, 0.5) << "view " << k << ": " << e << " mm off";
    EXPECT_TRUE(acceptance_warnings(r).empty()) << k;
  }
}

// The defect the calibration run found (seed 930158, before the basin probes): the vault
// alone, a dome seen from a guess 6.8 mm / 3.6° off, slid 13.5 mm along itself with a fitness
// of 0.97 and a TRE of 0.97 mm, and was reported acceptable. A weakly observed pose is now
// probed from farther off, and the probes' spread makes it unacceptable.
TEST(ModelRegistration, ADomeSlidAlongItselfIsNotAcceptable) {
  const auto scene = vault_scene(kMesh, 930005);
  const auto model = SurfaceModel::from_mesh(*scene.mesh, 1.0);
  std::mt19937_64 rng(930158);  // the eval's view 158 of seed 930000: the same draws
  const auto camera = hd_depth_camera();
  const SkullView v = draw_view(scene, camera, {}, rng);
  const Eigen::Isometry3d truth = v.T_camera_model.inverse();
  ModelRegistrationOptions o;
  o.base.fine_method = "robust";
  o.base.initial = perturbed_about(truth, v.window_mm, 15, 15, rng);
  o.base.tre_point_mm = v.window_mm;
  o.base.seed = 930158;
  const auto r = register_to_model(*model, v.cloud_mm, o);
  const double e = error_at_mm(r.T_target_source, truth, v.window_mm);
  std::printf("dome: %.2f mm off, fitness %.3f, observability %.4f, TRE %.2f mm, %d probes\n", e,
              r.fitness, r.observability, r.tre_mm, r.basin_probes);
  EXPECT_GT(r.basin_probes, 0);
  if (e > 2.0) {
    EXPECT_FALSE(acceptance_warnings(r).empty()) << e << " mm off and acceptable";
  }
  ModelRegistrationOptions unprobed = o;
  unprobed.probes = 0;
  const auto before = register_to_model(*model, v.cloud_mm, unprobed);
  EXPECT_GT(error_at_mm(before.T_target_source, truth, v.window_mm), 2.0)
      << "the view no longer reproduces the slide";
  EXPECT_TRUE(acceptance_warnings(before).empty())
      << "without the probes it was accepted (the defect)";
}

}  // namespace
}  // namespace cranio::registration
