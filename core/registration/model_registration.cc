#include "registration/model_registration.h"

#include <chrono>
#include <cmath>
#include <cstdio>

namespace cranio::registration {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void check(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw RegistrationError("invalid_parameter", field + ": " + what, {{"field", field}});
}

Cloud model_samples(const SurfaceModel& model) {
  Cloud c;
  c.reserve(model.size());
  for (const auto& p : model.points()) c.push_back(p.cast<double>());
  return c;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

std::vector<std::string> acceptance_warnings(const RegistrationResult& r, const Acceptance& a) {
  std::vector<std::string> w;
  if (!(r.fitness >= a.min_fitness))
    w.push_back("fitness " + fixed(r.fitness, 3) + " < " + fixed(a.min_fitness, 2) +
                ": the cloud is not well explained");
  if (r.degenerate)
    w.push_back("the surface seen does not constrain every direction of the pose (observability " +
                fixed(r.observability, 6) + "): view more of the skull's curvature");
  if (!(r.tre_mm <= a.max_tre_mm))
    w.push_back("estimated TRE " + fixed(r.tre_mm, 2) + " mm > " + fixed(a.max_tre_mm, 1) + " mm");
  return w;
}

RegistrationResult register_to_model(const SurfaceModel& model, const Cloud& source_mm,
                                     const ModelRegistrationOptions& mo) {
  const RegistrationOptions& o = mo.base;
  check(o.fine_method == "robust", "fine_method", "register_to_model runs \"robust\"");
  check(o.coarse_voxel_mm > 0 && o.coarse_voxel_mm <= 50, "coarse_voxel_mm", "must be in (0, 50]");
  check(o.inlier_mm > 0 && o.inlier_mm <= 50, "inlier_mm", "must be in (0, 50]");
  check(mo.quality_voxel_mm > 0 && mo.quality_voxel_mm <= 20, "quality_voxel_mm",
        "must be in (0, 20]");
  check(o.landmarks.empty() || o.landmarks.size() >= 3, "landmarks", "need at least 3 pairs");
  check(mo.restarts >= 0 && mo.restarts <= 32, "restarts", "must be 0..32");
  const auto t0 = Clock::now();
  RegistrationResult r;
  r.source_points = source_mm.size();
  r.target_points = model.size();
  r.fine_method = "robust";
  if (source_mm.size() < 50)
    throw RegistrationError(
        "registration_failed",
        "the cloud has " + std::to_string(source_mm.size()) + " points: at least 50 are needed");

  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (o.initial) {
    T = *o.initial;
    r.coarse_method = "initial";
  } else if (!o.landmarks.empty()) {
    T = coarse_landmarks(o.landmarks, &r);
  } else {
    T = coarse_fpfh(source_mm, model_samples(model), o, &r);
  }
  r.coarse_ms = ms_since(t0);

  const auto t1 = Clock::now();
  const RobustIcpResult fine = robust_icp(model, source_mm, T, mo.icp);
  r.T_target_source = fine.T_target_source;
  r.converged = fine.converged;
  r.fine_iterations = fine.iterations;
  r.fine_starts = fine.starts;
  r.fine_ms = ms_since(t1);

  // Quality on a grid of the cloud: the share of the cloud's points whose cell's mean lies
  // within inlier_mm of the model, and the cells' RMSE. Counting cells alike let the slivers
  // the grid cuts off the surface (one or two points: the sensor's full noise) pull the
  // fitness under 0.9 on views that fit to 0.1 mm.
  std::vector<int> counts;
  const Cloud grid = voxel_grid(source_mm, mo.quality_voxel_mm, &counts);
  r.fine_source_points = grid.size();
  r.fine_target_points = model.size();
  auto pairs_of = [&](const Cloud& points, std::vector<size_t>* which, double* sum2) {
    std::vector<PlanePair> pairs;
    pairs.reserve(points.size());
    uint32_t idx = 0;
    float d2 = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d p = r.T_target_source * points[i];
      if (!model.nearest(p.cast<float>(), float(o.inlier_mm), &idx, &d2)) continue;
      pairs.push_back({p, model.point(idx).cast<double>(), model.normal(idx).cast<double>()});
      if (which) which->push_back(i);
      *sum2 += d2;
    }
    return pairs;
  };
  double sum2 = 0;
  std::vector<size_t> on_model;
  const auto explained = pairs_of(grid, &on_model, &sum2);
  double explained_points = 0;
  for (const size_t i : on_model) explained_points += counts[i];
  r.fitness = source_mm.empty() ? 0 : explained_points / double(source_mm.size());
  r.rmse_mm = explained.empty() ? 0 : std::sqrt(sum2 / double(explained.size()));
  if (explained.size() < 50)
    throw RegistrationError("registration_failed",
                            "the alignment explains only " + std::to_string(explained.size()) +
                                " cells of the cloud (fitness " + std::to_string(r.fitness) + ")");

  // The covariance from the points the pose was fitted to (the last stage's grid): σ² H⁻¹
  // over a denser grid would count the same measurements twice and claim too little.
  double unused = 0;
  const auto pairs = pairs_of(fine.final_points, nullptr, &unused);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& pp : explained) c += pp.q_mm;
  r.tre_point_mm = o.tre_point_mm.value_or(c / double(explained.size()));
  const PoseUncertainty u = pose_uncertainty(pairs, r.tre_point_mm);
  r.observability = u.observability;
  r.degenerate = u.degenerate;
  r.tre_covariance_mm = u.tre_covariance_mm;

  // Restarts: the narrow stages again from nearby; how far the point of interest ends up
  // from this result is what the basin leaves undetermined.
  RobustIcpOptions again = mo.icp;
  again.restart_deg = 0;
  // On the last stage's grid as it is (a grid that fine keeps every point its own cell).
  again.fine_voxel_mm = again.coarse_voxel_mm = 1e-3;
  again.start_distance_mm =
      std::min(mo.icp.start_distance_mm, std::max(mo.icp.final_distance_mm, 1.5 * mo.restart_mm));
  again.max_points_per_stage = again.max_points_wide = mo.restart_points;
  std::mt19937_64 rng(o.seed);
  double spread2 = 0;
  const Eigen::Vector3d& x = r.tre_point_mm;
  for (int k = 0; k < mo.restarts; ++k) {
    const Eigen::Isometry3d start =
        restart_pose(r.T_target_source, x, mo.restart_mm, mo.restart_deg, rng);
    double moved_mm = 1e3;  // a restart that loses the model: the basin is no basin
    try {
      const auto t = robust_icp(model, fine.final_points, start, again);
      moved_mm = (t.T_target_source * (r.T_target_source.inverse() * x) - x).norm();
    } catch (const RegistrationError&) {
    }
    spread2 += moved_mm * moved_mm;
  }
  int runs = mo.restarts;
  // A weakly observed pose (a dome) may sit in one of a family of nearly equal fits along its
  // slide: probe that basin from farther off, the whole fine stage from each probe, on the
  // cloud's coarse grid. A probe that ends elsewhere counts at its distance.
  r.basin_probes = 0;
  if (r.observability < mo.probe_below_observability && mo.probes > 0) {
    RobustIcpOptions probe = mo.icp;
    probe.restart_deg = 0;
    probe.max_points_per_stage = probe.max_points_wide = mo.restart_points;
    // Only a probe that explains the cloud about as well (or better) is another answer; one
    // that ends in a visibly worse fit is a local minimum the data tell apart.
    const double own =
        surface_closeness(model, fine.final_points, r.T_target_source, mo.probe_score_scale_mm);
    for (int k = 0; k < mo.probes; ++k) {
      const Eigen::Isometry3d start =
          restart_pose(r.T_target_source, x, mo.probe_mm, mo.probe_deg, rng);
      ++r.basin_probes;
      try {
        const auto t = robust_icp(model, source_mm, start, probe);
        const double score =
            surface_closeness(model, fine.final_points, t.T_target_source, mo.probe_score_scale_mm);
        if (score < mo.probe_score_ratio * own) continue;
        const double moved_mm = (t.T_target_source * (r.T_target_source.inverse() * x) - x).norm();
        spread2 += moved_mm * moved_mm;
        ++runs;
      } catch (const RegistrationError&) {
        // A probe that loses the model says nothing about this basin.
      }
    }
  }
  r.tre_spread_mm = runs > 0 ? std::sqrt(spread2 / runs) : 0;
  // Below weak_observability a direction the surface barely pins magnifies what the
  // covariance does not model (the model's and the sensor's systematic errors): the gain grows
  // as 1/√observability there (calibrated on the ellipsoid phantom, docs/registration.md).
  const double gain =
      mo.tre_covariance_gain *
      std::max(1.0, std::sqrt(mo.weak_observability / std::max(r.observability, 1e-12)));
  r.tre_mm = std::sqrt(std::pow(gain * r.tre_covariance_mm, 2) + std::pow(r.tre_spread_mm, 2) +
                       std::pow(mo.tre_floor_mm, 2));
  r.total_ms = ms_since(t0);
  return r;
}

}  // namespace cranio::registration
