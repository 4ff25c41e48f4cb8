// Registration against a model built once (SurfaceModel: samples, normals and a k-d tree,
// cached per mesh by the server): the coarse stage from the guess, landmarks or FPFH + RANSAC
// on the model's samples, then the coarse-to-fine robust ICP (robust_icp.h), and the quality,
// observability and TRE estimate computed against the same model. What the route uses by
// default (fine_method "robust"); register_surface keeps PCL's point-to-plane and GICP.
#pragma once

#include "registration/robust_icp.h"
#include "registration/surface_model.h"
#include "registration/surface_registration.h"

namespace cranio::registration {

struct ModelRegistrationOptions {
  RegistrationOptions base;  // fine_method must be "robust"; coarse options, TRE point, seed
  RobustIcpOptions icp;
  double quality_voxel_mm = 2.0;  // fitness and RMSE on this grid
  // The TRE's restarts: from `restart_mm` / `restart_deg` off about the point of interest,
  // the last stages of the fine stage again (a flat or ambiguous basin moves them).
  double restart_mm = 1.0, restart_deg = 1.0;
  int restarts = 3;
  size_t restart_points = 1000;  // the restarts run on the last stage's grid thinned to this
  // Below this observability (a dome in view: the face-in-view skulls measure 0.01–0.06, the
  // vault alone 0.002–0.007) `probes` more runs of the whole fine stage from probe_mm /
  // probe_deg off; their spread joins the restarts'.
  double probe_below_observability = 0.012;
  int probes = 3;
  double probe_mm = 6.0, probe_deg = 6.0;
  // A probe counts when its closeness (surface_closeness at this scale over the last stage's
  // points) is at least this share of the result's own.
  double probe_score_scale_mm = 1.0, probe_score_ratio = 0.98;
  // The coarse stage without a guess or landmarks: "rotation_search" (below) or "fpfh"
  // (FPFH + RANSAC on the model's samples, register_surface's).
  std::string global_method = "rotation_search";
  int search_directions = 64, search_rolls = 12;  // 768 hypotheses (≈ 26° and 30° apart)
  int search_refine = 12;                         // the best-scored, refined by robust ICP
  size_t search_points = 400;                     // the cloud's grid for scoring and refining
  // tre_mm = √((k_cov·covariance)² + spread² + floor²): covariance alone assumes independent
  // errors; the camera's and the model's systematic ones (sampling, grazing views) are not.
  // Calibrated in docs/registration.md with cranio-registration-eval on seeds it does not
  // report.
  double tre_covariance_gain = 1.25, tre_floor_mm = 0.0;
  double weak_observability = 0.004;  // below it the gain grows as √(this / observability)
};

// What a session may rely on: most of the cloud explained, every direction of the pose seen,
// a small estimated TRE. Empty when acceptable; else why not, one line each.
struct Acceptance {
  double min_fitness = 0.9, max_tre_mm = 2.0;
};
std::vector<std::string> acceptance_warnings(const RegistrationResult& r, const Acceptance& a = {});

// The global coarse stage: hypothesize and verify over SO(3) — the cloud's camera-facing apex
// put on the model's outermost point along each of search_directions directions, turned
// search_rolls times about it; scored by surface_closeness; the best search_refine refined by
// robust ICP (a sampled, heuristic form of the exhaustive rotation search Go-ICP bounds —
// Yang, Li, Campbell & Jia, TPAMI 2016). Sets coarse_method "rotation_search".
Eigen::Isometry3d coarse_rotation_search(const SurfaceModel& model, const Cloud& source_mm,
                                         const ModelRegistrationOptions& options,
                                         RegistrationResult* result);

RegistrationResult register_to_model(const SurfaceModel& model, const Cloud& source_mm,
                                     const ModelRegistrationOptions& options);

}  // namespace cranio::registration
