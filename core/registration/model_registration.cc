#include "registration/model_registration.h"

#include <algorithm>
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

// Directions about evenly spread over the sphere (a Fibonacci lattice).
std::vector<Eigen::Vector3d> sphere_directions(int n) {
  std::vector<Eigen::Vector3d> d;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(std::max(0.0, 1 - z * z));
    d.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return d;
}

}  // namespace

Eigen::Isometry3d coarse_rotation_search(const SurfaceModel& model, const Cloud& source_mm,
                                         const ModelRegistrationOptions& mo,
                                         RegistrationResult* result) {
  // The camera sees the side of the head that faces it: the cloud's mean direction towards
  // the camera (n_cam, camera frame) is, after the true rotation, about the outward direction
  // d of the patch on the model. For directions d over the sphere and turns about d, the
  // cloud's most camera-facing point is put on the model's outermost point along d; each
  // hypothesis is scored by how much of a coarse grid of the cloud then lies on the model,
  // and the best few are refined by the whole robust fine stage.
  Cloud grid = voxel_grid(source_mm, 6.0);
  if (grid.size() > mo.search_points) {
    Cloud thin;
    const double stride = double(grid.size()) / double(mo.search_points);
    for (size_t k = 0; k < mo.search_points; ++k) thin.push_back(grid[size_t(double(k) * stride)]);
    grid.swap(thin);
  }
  Eigen::Vector3d c_s = Eigen::Vector3d::Zero(), to_cam = Eigen::Vector3d::Zero();
  for (const auto& p : grid) c_s += p, to_cam -= p.normalized();
  c_s /= double(std::max<size_t>(1, grid.size()));
  if (!(to_cam.norm() > 1e-9))
    throw RegistrationError("registration_failed",
                            "the cloud surrounds its camera: no side of it faces the camera");
  const Eigen::Vector3d n_cam = to_cam.normalized();
  double h = -1e300;
  for (const auto& p : grid) h = std::max(h, (p - c_s).dot(n_cam));
  const Eigen::Vector3d apex_s = c_s + h * n_cam;  // the cloud's most camera-facing point
  Eigen::Vector3d c_m = Eigen::Vector3d::Zero();
  for (const auto& p : model.points()) c_m += p.cast<double>();
  c_m /= double(model.size());
  struct Hypothesis {
    Eigen::Isometry3d T;
    double score;
  };
  std::vector<Hypothesis> hypotheses;
  for (const Eigen::Vector3d& d : sphere_directions(mo.search_directions)) {
    double best = -1e300;
    Eigen::Vector3d apex_m = c_m;
    for (const auto& pf : model.points()) {
      const double along = (pf.cast<double>() - c_m).dot(d);
      if (along > best) best = along, apex_m = pf.cast<double>();
    }
    const Eigen::Matrix3d align = Eigen::Quaterniond::FromTwoVectors(n_cam, d).toRotationMatrix();
    for (int k = 0; k < mo.search_rolls; ++k) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(2 * M_PI * k / mo.search_rolls, d).toRotationMatrix() * align;
      T.translation() = apex_m - T.linear() * apex_s;
      hypotheses.push_back({T, surface_closeness(model, grid, T, 3.0)});
    }
  }
  std::sort(hypotheses.begin(), hypotheses.end(),
            [](const Hypothesis& a, const Hypothesis& b) { return a.score > b.score; });
  RobustIcpOptions refine = mo.icp;
  refine.restart_deg = 0;
  refine.max_points_per_stage = refine.max_points_wide = mo.search_points;
  double best = -1;
  Eigen::Isometry3d chosen = hypotheses.front().T;
  const size_t keep = std::min(hypotheses.size(), size_t(std::max(1, mo.search_refine)));
  for (size_t i = 0; i < keep; ++i) {
    try {
      const auto t = robust_icp(model, source_mm, hypotheses[i].T, refine);
      const double score = surface_closeness(model, grid, t.T_target_source, 1.0);
      if (score > best) best = score, chosen = t.T_target_source;
    } catch (const RegistrationError&) {
      // This hypothesis left the model.
    }
  }
  if (best < 0)
    throw RegistrationError("registration_failed",
                            "the rotation search found no pose that keeps the cloud on the model: "
                            "is the model in view? Give landmarks or an initial pose");
  result->coarse_method = "rotation_search";
  result->coarse_fitness = best;
  return chosen;
}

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

  const auto given = coarse_given(o, &r);
  const Eigen::Isometry3d T = given ? *given
                              : mo.global_method == "fpfh"
                                  ? coarse_fpfh(source_mm, model_samples(model), o, &r)
                                  : coarse_rotation_search(model, source_mm, mo, &r);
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
