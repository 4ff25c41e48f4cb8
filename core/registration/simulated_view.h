// What a depth camera would see of a mesh: per pixel the nearest surface point (a z-buffer
// over dense surface samples), in the camera frame, with depth noise growing as z² like a
// structured-light sensor (σ_z = 2.85 mm · z[m]², Khoshelham & Elberink 2012, Kinect v1).
// Used to test registration against a known truth.
#pragma once

#include <Eigen/Geometry>

#include "registration/point_cloud.h"

namespace cranio::registration {

struct DepthCamera {
  int width = 640, height = 480;
  double fx = 525, fy = 525, cx = 319.5, cy = 239.5;  // Kinect v1 nominal
  double min_range_mm = 400, max_range_mm = 3500;
  double noise_mm_per_m2 = 2.85;
};

Cloud simulate_depth_view(const geometry::TriangleMesh& mesh,
                          const Eigen::Isometry3d& T_camera_model, const DepthCamera& camera,
                          uint64_t seed);

// A camera `distance_mm` from `target_mm` (model frame) along `view_dir` (towards the camera),
// looking at it: T_camera_model for simulate_depth_view.
Eigen::Isometry3d look_at(const Eigen::Vector3d& target_mm, const Eigen::Vector3d& view_dir,
                          double distance_mm);

}  // namespace cranio::registration
