#include "registration/simulated_view.h"

#include <limits>
#include <random>

namespace cranio::registration {

Cloud simulate_depth_view(const geometry::TriangleMesh& mesh,
                          const Eigen::Isometry3d& T_camera_model, const DepthCamera& cam,
                          uint64_t seed) {
  // Samples about a third of a pixel apart at the nearest range, so every pixel gets some.
  const double spacing_mm = 0.3 * cam.min_range_mm / cam.fx;
  const Cloud surface = sample_surface(mesh, std::max(0.2, spacing_mm), seed);
  std::vector<float> depth(size_t(cam.width) * size_t(cam.height),
                           std::numeric_limits<float>::infinity());
  std::vector<Eigen::Vector3d> point(depth.size());
  for (const auto& p_model : surface) {
    const Eigen::Vector3d p = T_camera_model * p_model;
    if (p.z() < cam.min_range_mm || p.z() > cam.max_range_mm) continue;
    const long u = std::lround(cam.fx * p.x() / p.z() + cam.cx);
    const long v = std::lround(cam.fy * p.y() / p.z() + cam.cy);
    if (u < 0 || v < 0 || u >= cam.width || v >= cam.height) continue;
    const size_t i = size_t(v) * size_t(cam.width) + size_t(u);
    if (p.z() < depth[i]) depth[i] = float(p.z()), point[i] = p;
  }
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ull);
  std::normal_distribution<double> g(0, 1);
  Cloud out;
  for (size_t i = 0; i < depth.size(); ++i) {
    if (!std::isfinite(depth[i])) continue;
    const double z_m = point[i].z() / 1000;
    // Noise along the viewing ray (the depth), as the sensor has it.
    const double dz = cam.noise_mm_per_m2 * z_m * z_m * g(rng);
    out.push_back(point[i] * (1 + dz / point[i].z()));
  }
  return out;
}

Eigen::Isometry3d look_at(const Eigen::Vector3d& target_mm, const Eigen::Vector3d& view_dir,
                          double distance_mm) {
  const Eigen::Vector3d z = -view_dir.normalized();  // the optical axis points at the target
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(z) * z;
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY().dot(z) * z;
  x.normalize();
  Eigen::Matrix3d R_model_camera;
  R_model_camera << x, z.cross(x), z;
  Eigen::Isometry3d T_model_camera = Eigen::Isometry3d::Identity();
  T_model_camera.linear() = R_model_camera;
  T_model_camera.translation() = target_mm + distance_mm * view_dir.normalized();
  return T_model_camera.inverse();
}

}  // namespace cranio::registration
