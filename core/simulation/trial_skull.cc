#include "simulation/trial_skull.h"

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>

#include "geometry/ct_import.h"
#include "geometry/model_import.h"
#include "phantom/anatomical_skull.h"
#include "phantom/synthetic_ct.h"
#include "phantom/window_sites.h"
#include "util/hash.h"

namespace cranio::simulation {
namespace {

// The voxel of the anatomical phantoms' CT: a clinical head CT's 0.5–1 mm; 0.8 keeps a CT
// to ~12 MB and 2.5 s (docs/simulator.md).
constexpr double kAnatomicalVoxelMm = 0.8;

std::shared_ptr<const CtVolume> volume_of(const phantom::CtImage& image) {
  std::vector<float> values(image.hu.begin(), image.hu.end());
  return std::make_shared<CtVolume>(image.dims, image.origin_mm,
                                    Eigen::Vector3d::Constant(image.spacing_mm),
                                    Eigen::Matrix3d::Identity(), std::move(values));
}

// The CT's bone surface as the server's import makes it (VTK flying edges at iso_hu).
geometry::TriangleMesh isosurface_of(const phantom::CtImage& image, double iso_hu) {
  const auto file =
      std::filesystem::temp_directory_path() / ("cranio-trial-" + random_hex(8) + ".mha");
  phantom::write_metaimage(image, file, false);
  geometry::TriangleMesh mesh;
  try {
    mesh = geometry::ct_isosurface(file, geometry::VolumeFormat::kMetaImage, iso_hu, nullptr);
  } catch (...) {
    std::filesystem::remove(file);
    throw;
  }
  std::filesystem::remove(file);
  return mesh;
}

}  // namespace

std::shared_ptr<const TrialSkull> TrialSkull::make(const std::string& spec, uint64_t seed,
                                                   const std::filesystem::path& template_mesh,
                                                   double iso_hu) {
  auto s = std::shared_ptr<TrialSkull>(new TrialSkull());
  if (spec == "phantom") {
    s->kind_ = "phantom";
    s->name_ = "phantom-" + std::to_string(seed);
    s->phantom_.seed = seed;
    s->mesh_ = phantom::PhantomSkull(s->phantom_).mesh();
    return s;
  }
  if (spec == "anatomical") {
    s->kind_ = "anatomical";
    s->name_ = "anatomical-" + std::to_string(seed);
    phantom::AnatomicalParams params;
    params.seed = seed;
    auto skull = std::make_shared<phantom::AnatomicalSkull>(
        phantom::SkullTemplate::load(template_mesh), params);
    phantom::CtParams ct;
    ct.voxel_mm = kAnatomicalVoxelMm;
    const phantom::CtImage image = phantom::synthesize_ct(*skull, ct);
    s->ct_ = volume_of(image);
    s->mesh_ = isosurface_of(image, 300);
    s->anatomical_ = skull;
    return s;
  }
  // A CT file.
  const std::filesystem::path file(spec);
  if (!std::filesystem::exists(file))
    throw std::invalid_argument("skull '" + spec +
                                "' is neither phantom, anatomical nor a CT file that exists");
  s->kind_ = "ct";
  s->name_ = file.stem().string();
  s->ct_ = std::make_shared<CtVolume>(CtVolume::read(file));
  s->ct_params_.bone_threshold = iso_hu;
  s->ct_params_.cortical_threshold = iso_hu + 500;
  const std::string ext = file.extension().string();
  s->mesh_ = geometry::ct_isosurface(
      file, ext == ".nii" ? geometry::VolumeFormat::kNifti : geometry::VolumeFormat::kMetaImage,
      iso_hu, nullptr);
  return s;
}

WindowChoice TrialSkull::draw_window(double radius_mm, uint64_t seed) const {
  std::mt19937_64 rng(seed * 6364136223846793005ull + 1442695040888963407ull);
  std::uniform_real_distribution<double> u(0, 1);
  WindowChoice w;
  if (kind_ == "phantom") {
    // Within 25° of the vertex, uniform by area.
    const phantom::PhantomSkull skull(phantom_);
    const double tilt = 25 * M_PI / 180 * std::sqrt(u(rng));
    const double azimuth = 2 * M_PI * u(rng);
    const Eigen::Vector3d dir(std::sin(tilt) * std::cos(azimuth),
                              std::sin(tilt) * std::sin(azimuth), std::cos(tilt));
    w.centre_mm = skull.outer_point_mm(dir);
    w.axis = dir;  // the planner takes the outer normal there
    w.region = "vertex";
    return w;
  }
  if (kind_ == "anatomical") {
    const auto& skull = *anatomical_;
    phantom::WindowLimits limits;
    limits.radius_min_mm = limits.radius_max_mm = radius_mm;
    const auto sites = phantom::draw_window_sites(skull, 1, seed, limits);
    w.centre_mm = sites.front().centre_mm;
    w.axis = sites.front().axis;
    w.region = phantom::region_name(sites.front().region);
    return w;
  }
  // A CT file: a random outward-facing triangle of the upper half of the bone surface.
  Eigen::Vector3d lo = mesh_.vertices_mm.front(), hi = lo;
  for (const auto& v : mesh_.vertices_mm) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  std::uniform_int_distribution<size_t> pick(0, mesh_.triangles.size() - 1);
  for (int attempt = 0; attempt < 100000; ++attempt) {
    const auto& t = mesh_.triangles[pick(rng)];
    const Eigen::Vector3d a = mesh_.vertices_mm[t[0]], b = mesh_.vertices_mm[t[1]],
                          c = mesh_.vertices_mm[t[2]];
    const Eigen::Vector3d mid = (a + b + c) / 3, n = (b - a).cross(c - a).normalized();
    if (mid.z() < centre.z() || n.dot((mid - centre).normalized()) < 0.8) continue;
    w.centre_mm = mid;
    w.axis = n;
    w.region = "ct";
    return w;
  }
  throw std::runtime_error("no outward-facing upper surface found on " + name_);
}

}  // namespace cranio::simulation
