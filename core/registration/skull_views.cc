#include "registration/skull_views.h"

#include <fstream>
#include <map>
#include <mutex>

#include "geometry/mesh_io.h"
#include "geometry/model_import.h"
#include "phantom/anatomical_skull.h"
#include "phantom/phantom_skull.h"
#include "phantom/skull_template.h"
#include "phantom/sphere_grid.h"

namespace cranio::registration {
namespace {

std::shared_ptr<const phantom::SkullTemplate> load_template(const std::filesystem::path& obj) {
  // Parsing the mesh and building the template takes seconds; every scene shares one.
  static std::mutex mutex;
  static std::map<std::filesystem::path, std::shared_ptr<const phantom::SkullTemplate>> loaded;
  std::lock_guard lock(mutex);
  auto& t = loaded[obj];
  if (!t) t = phantom::SkullTemplate::load(obj);
  return t;
}

Eigen::Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
}

// A direction within max_deg of `axis`, uniform over that cap's area.
Eigen::Vector3d within_cone(const Eigen::Vector3d& axis, double max_deg, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const double cos_max = std::cos(max_deg * M_PI / 180);
  const double c = 1 - u(rng) * (1 - cos_max), s = std::sqrt(std::max(0.0, 1 - c * c));
  const double phi = 2 * M_PI * u(rng);
  const Eigen::Vector3d a = axis.normalized();
  const Eigen::Vector3d e1 = a.unitOrthogonal(), e2 = a.cross(e1);
  return (c * a + s * (std::cos(phi) * e1 + std::sin(phi) * e2)).normalized();
}

}  // namespace

SkullScene real_skull_scene(const std::filesystem::path& obj) {
  // Every anatomical scene starts from this one: parse the OBJ once per path.
  static std::mutex mutex;
  static std::map<std::filesystem::path, SkullScene> loaded;
  std::lock_guard lock(mutex);
  if (const auto it = loaded.find(obj); it != loaded.end()) return it->second;
  const auto t = load_template(obj);
  std::ifstream in(obj, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + obj.string());
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  auto mesh = std::make_shared<geometry::TriangleMesh>(
      geometry::read_mesh(bytes, geometry::MeshFormat::kObj));
  for (auto& v : mesh->vertices_mm) v = t->A_template_mesh() * (v - t->mesh_frame().centre);
  SkullScene scene{"real outer surface", "real", mesh, [t](const Eigen::Vector3d& d) {
                     const Eigen::Vector3d u = d.normalized();
                     return Eigen::Vector3d(t->outer_radius().bilinear(phantom::plane_of(u)) * u);
                   }};
  return loaded.emplace(obj, std::move(scene)).first->second;
}

SkullScene anatomical_scene(const std::filesystem::path& obj, uint64_t seed) {
  phantom::AnatomicalParams p;
  p.seed = seed;
  const phantom::AnatomicalSkull skull(load_template(obj), p);
  // The phantom's outer surface is the template's scaled per axis (build_outer); the real
  // mesh scaled the same way is that surface with the face the phantom's vault cut drops.
  SkullScene s = real_skull_scene(obj);
  auto mesh = std::make_shared<geometry::TriangleMesh>(*s.mesh);
  const Eigen::Vector3d scales = skull.axis_scales();
  for (auto& v : mesh->vertices_mm) v = v.cwiseProduct(scales);
  const auto outer = s.outer_point_mm;
  return {"anatomical phantom " + std::to_string(seed), "anatomical", mesh,
          [outer, scales](const Eigen::Vector3d& d) {
            // The template's point in the direction that the scaling turns into d.
            const Eigen::Vector3d d_t = d.normalized().cwiseQuotient(scales);
            return Eigen::Vector3d(outer(d_t).cwiseProduct(scales));
          }};
}

SkullScene vault_scene(const std::filesystem::path& obj, uint64_t seed) {
  phantom::AnatomicalParams p;
  p.seed = seed;
  auto skull = std::make_shared<const phantom::AnatomicalSkull>(load_template(obj), p);
  return {"anatomical vault " + std::to_string(seed), "vault",
          std::make_shared<geometry::TriangleMesh>(skull->mesh()),
          [skull](const Eigen::Vector3d& d) {
            return skull->point_mm(phantom::Surface::kOuter, d.normalized());
          }};
}

SkullScene ellipsoid_scene() {
  auto skull = std::make_shared<const phantom::PhantomSkull>(phantom::PhantomParams{});
  return {"ellipsoid phantom", "ellipsoid", std::make_shared<geometry::TriangleMesh>(skull->mesh()),
          [skull](const Eigen::Vector3d& d) { return skull->outer_point_mm(d.normalized()); }};
}

SkullScene ct_scene(const std::filesystem::path& ct_file, double iso_hu) {
  std::ifstream in(ct_file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + ct_file.string());
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  geometry::ImportOptions options;
  options.iso_hu = iso_hu;
  auto mesh = std::make_shared<geometry::TriangleMesh>(
      geometry::import_model(bytes, ct_file.filename().string(), "", options).mesh);
  // The outer point along a ray: over surface samples 1 mm apart, the farthest from the
  // centre among those within 2 mm of the ray.
  auto samples = std::make_shared<Cloud>(sample_surface(*mesh, 1.0, 1));
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh->vertices_mm) box.extend(v);
  const Eigen::Vector3d centre = box.center();
  return {ct_file.filename().string() + " bone surface", "ct", mesh,
          [samples, centre](const Eigen::Vector3d& d) {
            const Eigen::Vector3d u = d.normalized();
            double best = -1;
            Eigen::Vector3d out = centre;
            for (const auto& p : *samples) {
              const Eigen::Vector3d r = p - centre;
              const double along = r.dot(u);
              if (along > best && (r - along * u).squaredNorm() <= 4.0) best = along, out = p;
            }
            return out;
          }};
}

DepthCamera hd_depth_camera() {
  DepthCamera c;
  c.width = 1280, c.height = 960, c.fx = c.fy = 1050, c.cx = 639.5, c.cy = 479.5;
  return c;
}

SkullView draw_view(const SkullScene& scene, const DepthCamera& camera, const ViewDraw& draw,
                    std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d site_dir = within_cone(Eigen::Vector3d::UnitZ(), draw.max_site_deg, rng);
  SkullView v;
  v.window_mm = scene.outer_point_mm(site_dir);
  const Eigen::Vector3d view_dir = within_cone(site_dir, draw.max_tilt_deg, rng);
  const double distance_mm =
      draw.min_distance_mm + u(rng) * (draw.max_distance_mm - draw.min_distance_mm);
  v.T_camera_model = look_at(v.window_mm, view_dir, distance_mm);
  v.cloud_mm = simulate_depth_view(*scene.mesh, v.T_camera_model, camera, rng());
  return v;
}

Eigen::Isometry3d perturbed_about(const Eigen::Isometry3d& T_model_camera,
                                  const Eigen::Vector3d& point_mm, double max_mm, double max_deg,
                                  std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d axis = random_unit(rng), dir = random_unit(rng);
  const double angle = u(rng) * max_deg * M_PI / 180, shift = u(rng) * max_mm;
  return Eigen::Translation3d(point_mm + shift * dir) * Eigen::AngleAxisd(angle, axis) *
         Eigen::Translation3d(-point_mm) * T_model_camera;
}

double error_at_mm(const Eigen::Isometry3d& T_model_camera, const Eigen::Isometry3d& truth,
                   const Eigen::Vector3d& point_mm) {
  return (T_model_camera * (truth.inverse() * point_mm) - point_mm).norm();
}

}  // namespace cranio::registration
