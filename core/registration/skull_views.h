// Depth-camera views of anatomical skulls with a known truth, for the registration tests, the
// benchmark and the calibration CLI (never only the ellipsoid): the real skull's outer surface
// (../shared/data/meshes/skull-outer.obj, face included, in the skull template's mm frame),
// seeded anatomical phantoms (their vault) and the ellipsoid phantom. A view is a window site
// over the vault, a camera looking at it from within `max_tilt_deg` of the site's outward
// direction, and a guess of T_model_camera that is off by up to a given error about the site.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <memory>
#include <random>
#include <string>

#include "geometry/triangle_mesh.h"
#include "registration/simulated_view.h"

namespace cranio::registration {

struct SkullScene {
  std::string name;  // "real outer surface", "anatomical phantom 11", "ellipsoid phantom"
  std::string kind;  // "real", "anatomical", "vault", "ellipsoid", "ct"
  std::shared_ptr<const geometry::TriangleMesh> mesh;
  // The outer surface's point in a direction from the skull's centre (model frame, +z up).
  std::function<Eigen::Vector3d(const Eigen::Vector3d&)> outer_point_mm;
};

SkullScene real_skull_scene(const std::filesystem::path& skull_outer_obj);
// An anatomical phantom's outer surface with the face below its vault cut (the real mesh
// morphed by the phantom's per-axis scales: what a camera sees of a head).
SkullScene anatomical_scene(const std::filesystem::path& skull_outer_obj, uint64_t seed);
// The phantom's own mesh: the vault alone (outer and inner surfaces), a dome without the
// face — the hard case, whose self-similar slides a registration must at least flag.
SkullScene vault_scene(const std::filesystem::path& skull_outer_obj, uint64_t seed);
SkullScene ellipsoid_scene();
// A real CT's bone surface (imported as craniod imports an upload: marching cubes at iso_hu),
// e.g. VTK's headsq.mha at 1150 HU. Its outer point in a direction is found on the mesh: the
// outermost surface sample within 2 mm of the ray from the bounding box's centre.
SkullScene ct_scene(const std::filesystem::path& ct_file, double iso_hu);

// 1280×960, f = 1050 px: a surgical-navigation depth camera's resolution, Kinect-like noise.
DepthCamera hd_depth_camera();

struct ViewDraw {
  double max_site_deg = 50;  // the site within this of the vertex (+z)
  double max_tilt_deg = 30;  // the camera within this of the site's direction
  double min_distance_mm = 500, max_distance_mm = 700;
};

struct SkullView {
  Eigen::Vector3d window_mm;         // the site, on the outer surface (model frame)
  Eigen::Isometry3d T_camera_model;  // the truth
  Cloud cloud_mm;                    // what the camera sees, camera frame
};

SkullView draw_view(const SkullScene& scene, const DepthCamera& camera, const ViewDraw& draw,
                    std::mt19937_64& rng);

// T_model_camera off the truth by a rotation of uniform angle in [0, max_deg] about a random
// axis through `point_mm` and a translation of uniform length in [0, max_mm]: the error a
// guess makes at the point of interest is then at most max_mm plus nothing from the turn.
Eigen::Isometry3d perturbed_about(const Eigen::Isometry3d& T_model_camera,
                                  const Eigen::Vector3d& point_mm, double max_mm, double max_deg,
                                  std::mt19937_64& rng);

// How far T_model_camera puts the truth's `point_mm` (model frame) from where it is.
double error_at_mm(const Eigen::Isometry3d& T_model_camera, const Eigen::Isometry3d& truth,
                   const Eigen::Vector3d& point_mm);

}  // namespace cranio::registration
