// Rigid registration of a depth-camera cloud (source, camera frame) to a model surface
// (target, model frame): coarse by FPFH features + RANSAC with pre-rejection, or from
// operator-picked landmark pairs (Umeyama), then fine by PCL point-to-plane ICP or GICP.
// Quality: fitness (share of source points within inlier_mm of the model after alignment),
// RMSE of those, and an estimated target registration error at a point of interest.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "registration/point_cloud.h"

namespace cranio::registration {

struct LandmarkPair {
  Eigen::Vector3d source_mm, target_mm;  // the same anatomical point in both frames
};

inline constexpr double kMinObservability = 1e-4;

struct RegistrationOptions {
  double coarse_voxel_mm = 3.0;  // features and RANSAC on this grid
  double fine_voxel_mm = 2.0;    // ICP on this grid (2 mm: faster and, measured, no less accurate)
  double normal_radius_mm = 4.0;
  double feature_radius_mm = 15.0;
  int ransac_iterations = 20000;
  double inlier_mm = 2.0;  // counts a point as explained by the model
  int icp_iterations = 60;
  // "robust" (register_to_model's coarse-to-fine robust ICP), or PCL's "point_to_plane" or
  // "gicp" (register_surface).
  std::string fine_method = "point_to_plane";
  std::optional<Eigen::Isometry3d> initial;     // T_target_source guess: skips the coarse stage
  std::vector<LandmarkPair> landmarks;          // ≥ 3: the coarse stage from them
  std::optional<Eigen::Vector3d> tre_point_mm;  // target frame; default: the overlap's centroid
  int tre_restarts = 4;                         // perturbed fine restarts for the TRE estimate
  uint64_t seed = 1;
};

struct RegistrationResult {
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  double fitness = 0;                               // 0..1
  double rmse_mm = 0;                               // over inliers
  double tre_mm = 0;                                // estimated TRE at tre_point
  double tre_covariance_mm = 0, tre_spread_mm = 0;  // its two parts
  Eigen::Vector3d tre_point_mm = Eigen::Vector3d::Zero();
  std::string coarse_method;  // "fpfh_ransac", "landmarks", "initial"
  double coarse_fitness = 0;
  double landmark_rmse_mm = -1;
  std::string fine_method;
  bool converged = false;
  // λ_min / λ_max of the point-to-plane normal matrix (about the overlap's centroid, rotations
  // scaled by its size): near 0 when some direction of the pose is not constrained by the
  // surface seen (a plane, a sphere). Below kMinObservability the result is degenerate.
  double observability = 0;
  bool degenerate = false;
  size_t source_points = 0, target_points = 0, fine_source_points = 0, fine_target_points = 0;
  double coarse_ms = 0, fine_ms = 0, total_ms = 0;
  int fine_iterations = 0, fine_starts = 0;  // robust ICP: Gauss-Newton steps, starts tried
  int basin_probes = 0;                      // register_to_model's far restarts (a weak pose)
};

// Throws RegistrationError("registration_failed", …) when no alignment explains the cloud,
// ("invalid_parameter", …, {field}) for bad options.
RegistrationResult register_surface(const Cloud& source_mm, const Cloud& target_mm,
                                    const RegistrationOptions& options);

// The fine stage alone on already-downsampled clouds (the benchmark's unit of work).
struct FineResult {
  Eigen::Isometry3d T_target_source;
  bool converged;
};
FineResult refine_icp(const Cloud& source_mm, const Cloud& target_mm,
                      const Eigen::Isometry3d& initial, const RegistrationOptions& options);
Cloud voxel_downsample(const Cloud& cloud_mm, double voxel_mm);
// The baseline a user would otherwise write: PCL's point-to-point IterativeClosestPoint on the
// raw clouds, correspondences up to max_distance_mm.
FineResult plain_pcl_icp(const Cloud& source_mm, const Cloud& target_mm,
                         const Eigen::Isometry3d& initial, int iterations, double max_distance_mm);

// The stages register_surface and register_to_model share.
// The coarse pose the caller gave: its initial guess, else Umeyama on its landmarks (sets
// coarse_method); nullopt when it gave neither and a global stage must find one.
std::optional<Eigen::Isometry3d> coarse_given(const RegistrationOptions& options,
                                              RegistrationResult* result);
Eigen::Isometry3d coarse_landmarks(const std::vector<LandmarkPair>& landmarks,
                                   RegistrationResult* result);
// FPFH features + RANSAC with pre-rejection on the coarse grid; sets coarse_method and
// coarse_fitness. Throws RegistrationError("registration_failed") when nothing fits.
Eigen::Isometry3d coarse_fpfh(const Cloud& source_mm, const Cloud& target_mm,
                              const RegistrationOptions& options, RegistrationResult* result);

// A source point after alignment, its model point and the model's normal there.
struct PlanePair {
  Eigen::Vector3d p_mm, q_mm, n;
};
struct PoseUncertainty {
  double observability = 0;  // as RegistrationResult::observability
  bool degenerate = true;
  double tre_covariance_mm = 0;  // √tr of σ² H⁻¹ carried to the point
};
PoseUncertainty pose_uncertainty(const std::vector<PlanePair>& pairs,
                                 const Eigen::Vector3d& point_mm);
// T moved by `deg` about a random axis through `point_mm` and `mm` in a random direction:
// where the TRE restarts start.
Eigen::Isometry3d restart_pose(const Eigen::Isometry3d& T, const Eigen::Vector3d& point_mm,
                               double mm, double deg, std::mt19937_64& rng);

}  // namespace cranio::registration
