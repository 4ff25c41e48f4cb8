// The fine stage on anatomical skulls: the real outer surface (meshes/skull-outer.obj in the
// template's mm frame) and seeded anatomical phantoms, seen by a simulated 1280×960 depth
// camera 600 mm away, from guesses up to 15 mm / 15° off (rotated about the window).
#include "registration/robust_icp.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "geometry/mesh_io.h"
#include "phantom/anatomical_skull.h"
#include "registration/simulated_view.h"
#include "registration/surface_registration.h"

namespace cranio::registration {
namespace {

const char* kMesh = CRANIO_SHARED_DATA "/meshes/skull-outer.obj";

struct Scene {
  std::string name;
  geometry::TriangleMesh mesh;
  Eigen::Vector3d window_mm;
  Eigen::Vector3d view_dir;  // towards the camera
};

std::shared_ptr<const phantom::SkullTemplate> skull_template() {
  static const auto t = phantom::SkullTemplate::load(kMesh);
  return t;
}

// The real skull's outer surface, face included, in the template frame (+z superior,
// +y posterior; mm at adult size).
Scene real_skull() {
  const auto t = skull_template();
  std::ifstream in(kMesh, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  Scene s{"real outer surface", geometry::read_mesh(bytes, geometry::MeshFormat::kObj), {}, {}};
  for (auto& v : s.mesh.vertices_mm) v = t->A_template_mesh() * (v - t->mesh_frame().centre);
  const Eigen::Vector3d d = Eigen::Vector3d(0.25, -0.35, 1).normalized();
  const double r = t->outer_radius().bilinear(phantom::plane_of(d));
  s.window_mm = r * d;
  s.view_dir = Eigen::Vector3d(0.2, -0.6, 1).normalized();  // from above the forehead
  return s;
}

Scene phantom_vault(uint64_t seed) {
  phantom::AnatomicalParams p;
  p.seed = seed;
  const phantom::AnatomicalSkull skull(skull_template(), p);
  const Eigen::Vector3d d = Eigen::Vector3d(-0.3, 0.2, 1).normalized();
  return {"anatomical phantom " + std::to_string(seed), skull.mesh(),
          skull.point_mm(phantom::Surface::kOuter, d), Eigen::Vector3d(-0.4, 0.3, 1).normalized()};
}

DepthCamera camera() {
  DepthCamera c;
  c.width = 1280, c.height = 960, c.fx = c.fy = 1050, c.cx = 639.5, c.cy = 479.5;
  return c;
}

// T_model_camera a random 0..max_mm / 0..max_deg away, rotated about the window.
Eigen::Isometry3d perturbed(const Eigen::Isometry3d& truth, const Eigen::Vector3d& window,
                            double max_mm, double max_deg, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  Eigen::Isometry3d P = Eigen::Isometry3d::Identity();
  P.linear() = Eigen::AngleAxisd(u(rng) * max_deg * M_PI / 180, axis).toRotationMatrix();
  return Eigen::Translation3d(window + u(rng) * max_mm * dir) * P * Eigen::Translation3d(-window) *
         truth;
}

double error_at(const Eigen::Isometry3d& T, const Eigen::Isometry3d& truth,
                const Eigen::Vector3d& window) {
  return (T * (truth.inverse() * window) - window).norm();
}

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

TEST(RobustIcp, VoxelGridKeepsOnePointPerCellAtItsMean) {
  const Cloud c = {{0.1, 0.1, 0.1}, {0.3, 0.3, 0.3}, {5.1, 0, 0}, {-0.5, 0, 0}};
  const Cloud g = voxel_grid(c, 1.0);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_TRUE(g[0].isApprox(Eigen::Vector3d(0.2, 0.2, 0.2)));
  EXPECT_TRUE(g[2].isApprox(Eigen::Vector3d(-0.5, 0, 0)));
}

// A regression guard, not the statistics (bench/registration_bench and docs/registration.md
// hold those): the real skull, face in view, from every guess; the anatomical vaults (a dome
// in view, whose self-similar rotations are local minima) from most.
TEST(RobustIcp, FromFifteenMillimetresAndDegreesOnAnatomicalSkulls) {
  const std::vector<Scene> scenes = {real_skull(), phantom_vault(11), phantom_vault(12)};
  std::mt19937_64 rng(4242);
  int total = 0, good = 0, real_good = 0;
  double worst_mm = 0;
  for (const auto& s : scenes) {
    const auto model = SurfaceModel::from_mesh(s.mesh, 1.0);
    const Eigen::Isometry3d T_camera_model = look_at(s.window_mm, s.view_dir, 600);
    const Cloud cloud = simulate_depth_view(s.mesh, T_camera_model, camera(), 7);
    const Eigen::Isometry3d truth = T_camera_model.inverse();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Isometry3d guess = perturbed(truth, s.window_mm, 15, 15, rng);
      const auto r = robust_icp(*model, cloud, guess, {});
      const double e = error_at(r.T_target_source, truth, s.window_mm);
      ++total;
      good += e <= 0.5;
      real_good += e <= 0.5 && &s == &scenes[0];
      worst_mm = std::max(worst_mm, e);
      const double guess_deg =
          Eigen::AngleAxisd((guess * truth.inverse()).linear()).angle() * 180 / M_PI;
      std::printf("%s guess %.1f mm %.1f° → %.2f mm (%d stages, %d iterations, %zu pairs)\n",
                  s.name.c_str(), error_at(guess, truth, s.window_mm), guess_deg, e, r.stages,
                  r.iterations, r.pairs);
    }
  }
  EXPECT_EQ(real_good, 4) << "the real skull from every guess";
  EXPECT_GE(good, 10) << good << " of " << total << "; worst " << worst_mm << " mm";
}

}  // namespace
}  // namespace cranio::registration
