#include "registration/robust_icp.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

namespace cranio::registration {

Cloud voxel_grid(const Cloud& cloud_mm, double voxel_mm, std::vector<int>* counts) {
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
  };
  auto key = [&](const Eigen::Vector3d& p) {
    const auto c = (p / voxel_mm).array().floor().cast<int64_t>();
    // 21 bits per axis: ±1 M cells, far more than any scene in mm.
    return (uint64_t(c.x() & 0x1fffff) << 42) | (uint64_t(c.y() & 0x1fffff) << 21) |
           uint64_t(c.z() & 0x1fffff);
  };
  std::unordered_map<uint64_t, Cell> cells;
  cells.reserve(cloud_mm.size() / 2 + 1);
  std::vector<uint64_t> order;  // first-seen order: the result does not depend on hashing
  for (const auto& p : cloud_mm) {
    const uint64_t k = key(p);
    auto [it, fresh] = cells.try_emplace(k);
    if (fresh) order.push_back(k);
    it->second.sum += p;
    ++it->second.n;
  }
  Cloud out;
  out.reserve(order.size());
  if (counts) counts->clear(), counts->reserve(order.size());
  for (const uint64_t k : order) {
    const Cell& c = cells[k];
    out.push_back(c.sum / c.n);
    if (counts) counts->push_back(c.n);
  }
  return out;
}

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// One Gauss-Newton step of the weighted point-to-plane problem about the current pose:
// δp = ω × p + t, so r + (p × n)·ω + n·t is the residual after the step.
struct Step {
  Vector6d xi = Vector6d::Zero();
  size_t pairs = 0;
  bool ok = false;
};

Step solve_step(const SurfaceModel& model, const Cloud& source, const Eigen::Isometry3d& T,
                double max_mm, double point_weight, float eps, bool grid) {
  const double mu = 0.25 * max_mm * max_mm;  // Geman-McClure scale: half the stage's distance
  Matrix6d H = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  Step s;
  uint32_t idx = 0;
  float d2 = 0;
  for (const auto& ps : source) {
    const Eigen::Vector3d p = T * ps;
    if (!(grid ? model.nearest_approx(p.cast<float>(), float(max_mm), &idx, &d2)
               : model.nearest(p.cast<float>(), float(max_mm), &idx, &d2, eps)))
      continue;
    const Eigen::Vector3d q = model.point(idx).cast<double>();
    const Eigen::Vector3d n = model.normal(idx).cast<double>();
    const double r = n.dot(p - q);
    const double w = std::pow(mu / (mu + r * r), 2);
    Vector6d J;
    J << p.cross(n), n;
    H.noalias() += w * J * J.transpose();
    g.noalias() += w * r * J;
    // A little of point-to-point (δe = −[p]× ω + t): on a dome the plane residuals leave the
    // slide along the surface free, and a free direction let steps run off (seen on the
    // anatomical vaults); this holds it without biasing the plane fit.
    Eigen::Matrix<double, 3, 6> Jp;
    Jp << 0, p.z(), -p.y(), 1, 0, 0,  //
        -p.z(), 0, p.x(), 0, 1, 0,    //
        p.y(), -p.x(), 0, 0, 0, 1;
    H.noalias() += point_weight * w * Jp.transpose() * Jp;
    g.noalias() += point_weight * w * Jp.transpose() * (p - q);
    ++s.pairs;
  }
  if (s.pairs < 6) return s;
  // A direction the surface cannot fix (a dome's spin) gets a tiny damping, not a wild step.
  H.diagonal().array() += 1e-9 * H.trace();
  s.xi = H.ldlt().solve(-g);
  s.ok = s.xi.allFinite();
  // No step longer than a third of the stage's distance (at 100 mm from the axis for the
  // rotation): pairs farther than that are not the ones the step was computed from.
  const double reach_mm = s.xi.tail<3>().norm() + 100.0 * s.xi.head<3>().norm();
  if (s.ok && reach_mm > max_mm / 3) s.xi *= (max_mm / 3) / reach_mm;
  return s;
}

Eigen::Isometry3d exp_se3(const Vector6d& xi) {
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = xi.head<3>();
  const double angle = w.norm();
  if (angle > 1e-12) D.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  D.translation() = xi.tail<3>();
  return D;
}

}  // namespace

namespace {

// Runs `distances`' stages from r->T_target_source; the grids are cached by voxel size.
void run_stages(const SurfaceModel& model, const Cloud& source_mm,
                const std::vector<double>& distances, const RobustIcpOptions& o,
                std::map<double, Cloud>* grids, RobustIcpResult* r) {
  for (const double d : distances) {
    const double voxel = std::clamp(d / 3, o.fine_voxel_mm, o.coarse_voxel_mm);
    const bool last = d <= o.final_distance_mm * 1.0001;
    const bool fine = d <= o.dense_below_mm;
    const size_t cap = fine ? o.max_points_per_stage : o.max_points_wide;
    // Grids are cached by voxel and cap (the sign tells the two caps apart).
    const double grid_key = fine ? voxel : -voxel;
    auto it = grids->find(grid_key);
    if (it == grids->end()) {
      Cloud grid = voxel_grid(source_mm, voxel);
      // Too many cells: a coarser grid, so every point of the cloud still counts (a stride
      // over the cells would drop most of the measurements, and the fit's noise with them).
      for (double v = voxel; cap > 0 && grid.size() > cap && v < 4 * voxel;) {
        v *= 1.05 * std::sqrt(double(grid.size()) / double(cap));
        grid = voxel_grid(source_mm, v);
      }
      if (grid.size() > cap && cap > 0) {
        Cloud thin;
        thin.reserve(cap);
        const double stride = double(grid.size()) / double(cap);
        for (size_t k = 0; k < cap; ++k) thin.push_back(grid[size_t(double(k) * stride)]);
        grid.swap(thin);
      }
      it = grids->emplace(grid_key, std::move(grid)).first;
    }
    const Cloud& source = it->second;
    if (last) r->final_points = source;
    // A stage before the last only has to hand the next one a pose inside its reach.
    const double converged_mm =
        last ? o.step_converged_mm : std::max(o.stage_converged_mm, 0.01 * d);
    ++r->stages;
    r->converged = false;
    for (int k = 0; k < o.max_iterations_per_stage; ++k) {
      const Step s = solve_step(model, source, r->T_target_source, d,
                                fine ? o.point_weight_dense : o.point_weight_wide,
                                fine ? 0.0f : float(o.wide_search_eps), o.closest_point_grid);
      ++r->iterations;
      r->pairs = s.pairs;
      if (!s.ok)
        throw RegistrationError("registration_failed", "robust ICP: only " +
                                                           std::to_string(s.pairs) +
                                                           " points of the cloud lie within " +
                                                           std::to_string(d) + " mm of the model");
      r->T_target_source = exp_se3(s.xi) * r->T_target_source;
      // How far the step moved the cloud, at its typical radius from the rotation axis.
      const double moved_mm = s.xi.tail<3>().norm() + 100.0 * s.xi.head<3>().norm();
      if (moved_mm < converged_mm) {
        r->converged = true;
        break;
      }
    }
  }
}

// Σ over the grid's points of a Geman-McClure weight of their distance to the model: how
// much of the cloud lies on the model (1 per point on it, → 0 far off).
double closeness(const SurfaceModel& model, const Cloud& grid, const Eigen::Isometry3d& T,
                 double scale_mm) {
  double sum = 0;
  uint32_t idx = 0;
  float d2 = 0;
  const double mu = scale_mm * scale_mm;
  for (const auto& p : grid)
    if (model.nearest((T * p).cast<float>(), float(3 * scale_mm), &idx, &d2))
      sum += std::pow(mu / (mu + d2), 2);
  return sum;
}

}  // namespace

double surface_closeness(const SurfaceModel& model, const Cloud& source_mm,
                         const Eigen::Isometry3d& T, double scale_mm) {
  return source_mm.empty() ? 0
                           : closeness(model, source_mm, T, scale_mm) / double(source_mm.size());
}

RobustIcpResult robust_icp(const SurfaceModel& model, const Cloud& source_mm,
                           const Eigen::Isometry3d& initial, const RobustIcpOptions& o) {
  if (!(o.final_distance_mm > 0 && o.start_distance_mm >= o.final_distance_mm))
    throw RegistrationError("invalid_parameter",
                            "robust ICP: 0 < final_distance_mm <= start_distance_mm");
  if (!(o.fine_voxel_mm > 0 && o.coarse_voxel_mm >= o.fine_voxel_mm))
    throw RegistrationError("invalid_parameter",
                            "robust ICP: 0 < fine_voxel_mm <= coarse_voxel_mm");
  RobustIcpResult r;
  r.T_target_source = initial;
  // The stages' distances, halving down to the final one.
  std::vector<double> distances;
  for (double d = o.start_distance_mm; d > o.final_distance_mm * 1.0001; d *= 0.5)
    distances.push_back(d);
  distances.push_back(o.final_distance_mm);
  std::map<double, Cloud> grids;  // by voxel size, built once each
  std::vector<double> wide, narrow;
  for (const double d : distances) (d >= o.wide_until_mm ? wide : narrow).push_back(d);
  // The starts: the guess, and the guess turned about the cloud's centre (model frame).
  std::vector<Eigen::Isometry3d> starts = {initial};
  if (o.restart_deg > 0 && !wide.empty()) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : source_mm) c += p;
    c = initial * (c / double(std::max<size_t>(1, source_mm.size())));
    for (int axis = 0; axis < 3; ++axis)
      for (const double sign : {-1.0, 1.0}) {
        const Eigen::AngleAxisd turn(sign * o.restart_deg * M_PI / 180,
                                     Eigen::Vector3d::Unit(axis));
        starts.push_back(Eigen::Translation3d(c) * turn * Eigen::Translation3d(-c) * initial);
      }
  }
  r.starts = int(starts.size());
  if (starts.size() == 1) {
    run_stages(model, source_mm, distances, o, &grids, &r);
    return r;
  }
  double best = -1;
  RobustIcpResult chosen;
  for (size_t i = 0; i < starts.size(); ++i) {
    RobustIcpResult t;
    t.T_target_source = starts[i];
    try {
      run_stages(model, source_mm, wide, o, &grids, &t);
    } catch (const RegistrationError&) {
      continue;  // this start left the model
    }
    const double score =
        closeness(model, grids.begin()->second, t.T_target_source, 0.5 * o.wide_until_mm);
    r.iterations += t.iterations;
    if (score > best) best = score, chosen = t, r.chosen_start = int(i);
    if (i == 0 && score >= o.accept_share * double(grids.begin()->second.size())) {
      r.starts = 1;
      break;
    }
  }
  if (best < 0)
    throw RegistrationError("registration_failed",
                            "robust ICP: from no start does the cloud stay near the model");
  r.T_target_source = chosen.T_target_source;
  r.stages = chosen.stages;
  // With no narrow stage (final_distance_mm ≥ wide_until_mm) the chosen start's last stage is
  // the final one.
  r.final_points = std::move(chosen.final_points);
  r.converged = chosen.converged;
  r.pairs = chosen.pairs;
  run_stages(model, source_mm, narrow, o, &grids, &r);
  return r;
}

}  // namespace cranio::registration
