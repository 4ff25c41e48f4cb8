// Registration of a ~50k-point depth-camera view of the phantom (a 1280×960 camera 600 mm
// away, Kinect-like noise) to the model sampled at 1 mm, from a rough guess 10 mm / 8° off:
// Cranio's fine stage (crop, 1 mm voxels, normals, point-to-plane ICP), the same with the TRE
// estimate, and the baseline plain PCL point-to-point ICP on the raw clouds. Counters report
// the error at the window (mm), so speed is not bought with accuracy.
#include <benchmark/benchmark.h>

#include "phantom/phantom_skull.h"
#include "registration/model_registration.h"
#include "registration/robust_icp.h"
#include "registration/simulated_view.h"
#include "registration/skull_views.h"
#include "registration/surface_registration.h"

namespace {

using namespace cranio;

struct Scene {
  registration::Cloud cloud, model;
  Eigen::Isometry3d truth, guess;  // T_model_camera
  Eigen::Vector3d centre;
  Scene() {
    const phantom::PhantomSkull skull{phantom::PhantomParams{}};
    centre = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d T_camera_model =
        registration::look_at(centre, Eigen::Vector3d(0.5, -0.2, 1), 600);
    registration::DepthCamera cam;
    cam.width = 1280, cam.height = 960, cam.fx = cam.fy = 1050, cam.cx = 639.5, cam.cy = 479.5;
    cloud = registration::simulate_depth_view(skull.mesh(), T_camera_model, cam, 3);
    model = registration::sample_surface(skull.mesh(), 1.0, 1);
    truth = T_camera_model.inverse();
    guess = Eigen::Translation3d(Eigen::Vector3d(6, -5, 6)) *
            Eigen::AngleAxisd(8 * M_PI / 180, Eigen::Vector3d(1, -1, 0.5).normalized()) * truth;
  }
  double error_mm(const Eigen::Isometry3d& T) const {
    return (T * (truth.inverse() * centre) - centre).norm();
  }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

void BM_CranioFineStage(benchmark::State& state) {
  const auto& s = scene();
  registration::RegistrationOptions o;
  o.initial = s.guess;
  o.tre_restarts = static_cast<int>(state.range(0));
  o.fine_voxel_mm = double(state.range(1)) / 10;
  o.tre_point_mm = s.centre;
  double err = 0;
  for (auto _ : state) {
    const auto r = registration::register_surface(s.cloud, s.model, o);
    err = s.error_mm(r.T_target_source);
    benchmark::DoNotOptimize(r);
  }
  state.counters["cloud_points"] = double(s.cloud.size());
  state.counters["error_mm"] = err;
}
// Args: TRE restarts, fine voxel in 0.1 mm.
BENCHMARK(BM_CranioFineStage)
    ->Args({0, 10})
    ->Args({0, 20})
    ->Args({4, 20})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

void BM_PlainPclIcpBaseline(benchmark::State& state) {
  const auto& s = scene();
  double err = 0;
  for (auto _ : state) {
    const auto r = registration::plain_pcl_icp(s.cloud, s.model, s.guess, 50, 10.0);
    err = s.error_mm(r.T_target_source);
    benchmark::DoNotOptimize(r);
  }
  state.counters["cloud_points"] = double(s.cloud.size());
  state.counters["error_mm"] = err;
}
BENCHMARK(BM_PlainPclIcpBaseline)->Unit(benchmark::kMillisecond)->Iterations(3);

// The real skull's outer surface (meshes/skull-outer.obj in the template frame, face in
// view) from a guess 12 mm / 12° off about the window: Cranio's robust ICP against a cached
// SurfaceModel, PCL point-to-plane ICP and PCL GICP (the existing fine stage with each), and
// plain PCL ICP. error_mm is at the window.
// The real skull's outer surface (face included), a 1280×960 camera 600 mm above the
// forehead, a guess 12 mm / 12° off about the window (the view of tests/unit/robust_icp_test).
struct RealScene {
  registration::Cloud cloud, model_points;
  std::shared_ptr<const registration::SurfaceModel> model;
  Eigen::Isometry3d truth, guess;
  Eigen::Vector3d window;
  RealScene() {
    const auto scene = registration::real_skull_scene(CRANIO_SHARED_DATA "/meshes/skull-outer.obj");
    window = scene.outer_point_mm(Eigen::Vector3d(0.25, -0.35, 1));
    const Eigen::Isometry3d T_camera_model =
        registration::look_at(window, Eigen::Vector3d(0.2, -0.6, 1), 600);
    cloud = registration::simulate_depth_view(*scene.mesh, T_camera_model,
                                              registration::hd_depth_camera(), 3);
    model = registration::SurfaceModel::from_mesh(*scene.mesh, 1.0);
    model_points = registration::sample_surface(*scene.mesh, 1.0, 1);
    truth = T_camera_model.inverse();
    guess = Eigen::Translation3d(window + Eigen::Vector3d(7, -7, 7)) *
            Eigen::AngleAxisd(12 * M_PI / 180, Eigen::Vector3d(1, -1, 0.5).normalized()) *
            Eigen::Translation3d(-window) * truth;
  }
  double error_mm(const Eigen::Isometry3d& T) const {
    return registration::error_at_mm(T, truth, window);
  }
};

const RealScene& real_scene() {
  static const RealScene s;
  return s;
}

void BM_RealSkull_SurfaceModelBuild(benchmark::State& state) {
  const auto& s = real_scene();
  for (auto _ : state)
    benchmark::DoNotOptimize(registration::SurfaceModel::from_points(s.model_points));
  state.counters["model_points"] = double(s.model_points.size());
}
BENCHMARK(BM_RealSkull_SurfaceModelBuild)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_RealSkull_RobustIcp(benchmark::State& state) {
  const auto& s = real_scene();
  registration::RobustIcpOptions o;
  o.restart_deg = double(state.range(0));
  o.closest_point_grid = state.range(1) != 0;
  uint32_t i = 0;
  float d2 = 0;
  s.model->nearest_approx(Eigen::Vector3f::Zero(), 2, &i, &d2);  // the grids built beforehand
  s.model->nearest_approx(Eigen::Vector3f::Zero(), 10, &i, &d2);
  double err = 0;
  for (auto _ : state) {
    const auto r = registration::robust_icp(*s.model, s.cloud, s.guess, o);
    err = s.error_mm(r.T_target_source);
  }
  state.counters["cloud_points"] = double(s.cloud.size());
  state.counters["error_mm"] = err;
}
// Args: restart_deg (0: one start), pairs from the closest-point grids (1) or the k-d tree (0).
BENCHMARK(BM_RealSkull_RobustIcp)
    ->Args({8, 1})
    ->Args({8, 0})
    ->Args({0, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);

// Building the model's two closest-point grids (once per model, on first use).
void BM_RealSkull_ClosestPointGrids(benchmark::State& state) {
  const auto scene = registration::real_skull_scene(CRANIO_SHARED_DATA "/meshes/skull-outer.obj");
  for (auto _ : state) {
    state.PauseTiming();
    auto model = registration::SurfaceModel::from_mesh(*scene.mesh, 1.0);
    state.ResumeTiming();
    uint32_t i = 0;
    float d2 = 0;
    model->nearest_approx(Eigen::Vector3f::Zero(), 2, &i, &d2);
    model->nearest_approx(Eigen::Vector3f::Zero(), 10, &i, &d2);
  }
}
BENCHMARK(BM_RealSkull_ClosestPointGrids)->Unit(benchmark::kMillisecond)->Iterations(2);

// The route's whole robust path from the guess: fine stage, quality, covariance, restarts.
void BM_RealSkull_RegisterToModel(benchmark::State& state) {
  const auto& s = real_scene();
  registration::ModelRegistrationOptions o;
  o.base.fine_method = "robust";
  o.base.initial = s.guess;
  o.base.tre_point_mm = s.window;
  uint32_t i = 0;
  float d2 = 0;
  s.model->nearest_approx(Eigen::Vector3f::Zero(), 2, &i, &d2);  // the grids built beforehand
  s.model->nearest_approx(Eigen::Vector3f::Zero(), 10, &i, &d2);
  double err = 0, fine_ms = 0, tre = 0;
  for (auto _ : state) {
    const auto r = registration::register_to_model(*s.model, s.cloud, o);
    err = s.error_mm(r.T_target_source);
    fine_ms = r.fine_ms;
    tre = r.tre_mm;
  }
  state.counters["error_mm"] = err;
  state.counters["fine_ms"] = fine_ms;
  state.counters["tre_mm"] = tre;
}
BENCHMARK(BM_RealSkull_RegisterToModel)->Unit(benchmark::kMillisecond)->Iterations(5);

// No guess: the global stage then the fine stage — the rotation search (the default) against
// PCL's FPFH + RANSAC (what the route ran before), on the same view.
void BM_RealSkull_GlobalRegistration(benchmark::State& state) {
  const auto& s = real_scene();
  registration::ModelRegistrationOptions o;
  o.base.fine_method = "robust";
  o.base.tre_point_mm = s.window;
  o.global_method = state.range(0) ? "fpfh" : "rotation_search";
  double err = 0;
  for (auto _ : state) {
    try {
      err = s.error_mm(registration::register_to_model(*s.model, s.cloud, o).T_target_source);
    } catch (const registration::RegistrationError&) {
      err = -1;  // nothing found
    }
  }
  state.counters["error_mm"] = err;
}
// Arg: 0 rotation search, 1 FPFH + RANSAC.
BENCHMARK(BM_RealSkull_GlobalRegistration)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

void BM_RealSkull_SurfaceModelFromMesh(benchmark::State& state) {
  const auto scene = registration::real_skull_scene(CRANIO_SHARED_DATA "/meshes/skull-outer.obj");
  size_t n = 0;
  for (auto _ : state) n = registration::SurfaceModel::from_mesh(*scene.mesh, 1.0)->size();
  state.counters["model_points"] = double(n);
}
BENCHMARK(BM_RealSkull_SurfaceModelFromMesh)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_RealSkull_PclFineStage(benchmark::State& state) {
  const auto& s = real_scene();
  registration::RegistrationOptions o;
  o.initial = s.guess;
  o.tre_restarts = 0;
  o.tre_point_mm = s.window;
  o.fine_method = state.range(0) ? "gicp" : "point_to_plane";
  double err = 0;
  for (auto _ : state) {
    const auto r = registration::register_surface(s.cloud, s.model_points, o);
    err = s.error_mm(r.T_target_source);
  }
  state.counters["error_mm"] = err;
}
// Arg: 0 PCL point-to-plane ICP, 1 PCL GICP.
BENCHMARK(BM_RealSkull_PclFineStage)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_RealSkull_PlainPclIcp(benchmark::State& state) {
  const auto& s = real_scene();
  double err = 0;
  for (auto _ : state) {
    const auto r = registration::plain_pcl_icp(s.cloud, s.model_points, s.guess, 50, 10.0);
    err = s.error_mm(r.T_target_source);
  }
  state.counters["error_mm"] = err;
}
BENCHMARK(BM_RealSkull_PlainPclIcp)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
