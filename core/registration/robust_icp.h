// The fine stage: point-to-plane ICP against a SurfaceModel, coarse to fine, with a robust
// kernel. Each stage halves the correspondence distance (from start_distance_mm down to
// final_distance_mm) and takes the source on a grid a third as fine (between the two voxel
// sizes): the first stages see the whole shape through wide, heavily down-weighted pairs, the
// last ones only close pairs on a dense grid. Residuals are weighted by Geman-McClure with its
// scale tied to the stage's distance (graduated non-convexity, as in Zhou, Park & Koltun,
// "Fast Global Registration", ECCV 2016), so far pairs pull without dominating.
#pragma once

#include <Eigen/Geometry>

#include "registration/point_cloud.h"
#include "registration/surface_model.h"

namespace cranio::registration {

struct RobustIcpOptions {
  double start_distance_mm = 24;  // pairs up to this far at the first stage
  double final_distance_mm = 1.5;
  double coarse_voxel_mm = 6;  // the source grid of the first stages
  double fine_voxel_mm = 2.5;  // … and of the last
  int max_iterations_per_stage = 25;
  // Besides the guess, start the wide stages from it turned ±this about three axes through
  // the cloud (a dome's self-similar rotations are the local minima a single start falls
  // into); the start whose cloud lies closest to the model after them goes on. 0: one start.
  double restart_deg = 8;
  double wide_until_mm = 6;  // the stages at or above this distance run from every start
  // The guess alone when, after the wide stages, this share of its grid lies on the model
  // (Geman-McClure weights at 3 mm): the other starts are for fits that are visibly poor.
  double accept_share = 0.75;
  // A stage's grid thinned to at most this many points (an even stride): the step's accuracy
  // comes from thousands of pairs, its cost from every one of them.
  size_t max_points_per_stage = 3000;  // at and below dense_below_mm
  size_t max_points_wide = 1200;       // above it: the wide stages only find the basin
  double dense_below_mm = 3.0;
  // Point-to-point's share beside point-to-plane. On a dome the planes leave a slide along the
  // surface free, and a free direction lets the wide stages' steps run off; near the solution
  // the same term pulls towards the model's samples (a bias, and the slow convergence of
  // point-to-point ICP along a slide), so the dense stages use the planes alone.
  double point_weight_wide = 0.05, point_weight_dense = 0.0;
  // The wide stages' pairs may be up to (1 + eps) times the nearest distance: they only pull
  // the cloud into the basin, and the approximate search is faster.
  double wide_search_eps = 0.5;
  // Pairs through the model's closest-point grids (SurfaceModel::nearest_approx) instead of
  // its k-d tree: O(1) a query; false for the tree (the benchmark's comparison).
  bool closest_point_grid = true;
  double step_converged_mm =
      0.01;  // a step that moves the source less than this ends the last stage
  double stage_converged_mm = 0.05;  // … and the stages before it (or 1 % of their distance)
};

struct RobustIcpResult {
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  int stages = 0, iterations = 0;
  size_t pairs = 0;        // correspondences in the last iteration
  bool converged = false;  // the last stage ended on a small step, not its iteration cap
  int starts = 1, chosen_start = 0;
  Cloud final_points;  // the last stage's grid (camera frame): the points the pose rests on
};

// `source_mm` in the camera frame, `initial` T_model_camera. Throws RegistrationError
// ("registration_failed") if fewer than 6 pairs remain at some stage.
RobustIcpResult robust_icp(const SurfaceModel& model, const Cloud& source_mm,
                           const Eigen::Isometry3d& initial, const RobustIcpOptions& options);

// The mean over the cloud's points of a Geman-McClure weight of their distance to the model
// at `scale_mm` (1 on the model, → 0 far off): how well a pose explains the cloud.
double surface_closeness(const SurfaceModel& model, const Cloud& source_mm,
                         const Eigen::Isometry3d& T, double scale_mm);

// Grid down-sampling (one point per occupied cell, the cell's mean), without PCL: cells are
// hashed, so the extent of the cloud does not matter.
// `counts`, if given, receives how many of the cloud's points each cell holds.
Cloud voxel_grid(const Cloud& cloud_mm, double voxel_mm, std::vector<int>* counts = nullptr);

}  // namespace cranio::registration
