#include "robot/tool_twist.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "robot/inverse_kinematics.h"

namespace cranio::robot {

Eigen::Isometry3d twisted(const Eigen::Isometry3d& T_base_tcp, double psi_rad) {
  Eigen::Isometry3d out = T_base_tcp;
  out.linear() = T_base_tcp.linear() * Eigen::AngleAxisd(psi_rad, Eigen::Vector3d::UnitY());
  return out;
}

void untwist_wrench(const double* in, double* out, uint64_t count, double psi_rad) {
  // Rot_y(ψ) = [c 0 s; 0 1 0; −s 0 c], on the force and on the moment alike.
  const double c = std::cos(psi_rad), s = std::sin(psi_rad);
  for (uint64_t k = 0; k < count; ++k) {
    const double* w = in + 6 * k;
    double* o = out + 6 * k;
    for (int v = 0; v < 6; v += 3) {
      const double x = w[v], y = w[v + 1], z = w[v + 2];
      o[v] = c * x + s * z;
      o[v + 1] = y;
      o[v + 2] = -s * x + c * z;
    }
  }
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// The poses the servo passes: every one far enough (position or turn) from the last kept.
std::vector<Eigen::Isometry3d> samples(const std::vector<Eigen::Isometry3d>& path,
                                       double sample_mm) {
  std::vector<Eigen::Isometry3d> out;
  for (const auto& T : path) {
    if (!out.empty()) {
      const double moved_mm = (T.translation() - out.back().translation()).norm();
      const double turned_rad =
          Eigen::AngleAxisd(out.back().linear().transpose() * T.linear()).angle();
      if (moved_mm < sample_mm && turned_rad < 10 * kPi / 180) continue;
    }
    out.push_back(T);
  }
  if (!path.empty() && !out.back().isApprox(path.back())) out.push_back(path.back());
  return out;
}

// The least joint margin along the samples turned by ψ; −∞ when the IK loses the path.
std::pair<double, int> margin_along(const KinematicChain& chain,
                                    const std::vector<Eigen::Isometry3d>& path, double psi_rad,
                                    const std::vector<double>& limits_rad,
                                    const JointVector& q_seed) {
  const auto& joints = chain.joints();
  std::vector<double> lower(joints.size()), upper(joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    const double guard = j < limits_rad.size() ? limits_rad[j] : kPi;
    lower[j] = std::max(joints[j].lower_rad, -guard);
    upper[j] = std::min(joints[j].upper_rad, guard);
  }
  double least = std::numeric_limits<double>::infinity();
  int which = -1;
  JointVector q = q_seed;
  for (const auto& T : path) {
    const IkResult ik = solve_ik(chain, twisted(T, psi_rad), q);
    if (!ik.converged) return {-std::numeric_limits<double>::infinity(), -1};
    q = ik.q;
    for (size_t j = 0; j < joints.size(); ++j) {
      const double m = std::min(upper[j] - q[Eigen::Index(j)], q[Eigen::Index(j)] - lower[j]);
      if (m < least) {
        least = m;
        which = int(j);
      }
    }
  }
  return {least, which};
}

}  // namespace

ToolTwist choose_tool_twist(const KinematicChain& chain,
                            const std::vector<Eigen::Isometry3d>& path_base,
                            const std::vector<double>& limits_rad, const JointVector& q_seed,
                            const ToolTwistOptions& options) {
  ToolTwist best;
  if (path_base.empty() || q_seed.size() != chain.dof()) return best;
  const auto path = samples(path_base, std::max(0.1, options.sample_mm));
  const auto [m0, j0] = margin_along(chain, path, 0.0, limits_rad, q_seed);
  best.margin_untwisted_rad = m0;
  best.margin_rad = m0;
  best.joint = j0;
  if (m0 >= options.keep_if_margin_rad) return best;
  const int n = std::max(2, options.candidates);
  for (int k = 1; k < n; ++k) {
    // ψ in (−π, π], the small turns first so that a tie keeps the smaller one.
    const int step = (k + 1) / 2;
    const double psi = (k % 2 ? 1 : -1) * 2 * kPi * step / n;
    if (psi <= -kPi + 1e-12) continue;
    const auto [m, j] = margin_along(chain, path, psi, limits_rad, q_seed);
    if (m > best.margin_rad + 1e-9) {
      best.psi_rad = psi;
      best.margin_rad = m;
      best.joint = j;
    }
  }
  return best;
}

}  // namespace cranio::robot
