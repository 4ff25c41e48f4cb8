#include "robot/inverse_kinematics.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace cranio::robot {
namespace {

// Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e, with the rotation rows weighted so mm and rad are comparable.
JointVector dls(const Jacobian& J, const Eigen::Matrix<double, 6, 1>& e, double damping,
                double rotation_weight) {
  Eigen::Matrix<double, 6, 6> W = Eigen::Matrix<double, 6, 6>::Identity();
  W.bottomRightCorner<3, 3>() *= rotation_weight;
  const Jacobian Jw = W * J;
  const Eigen::Matrix<double, 6, 1> ew = W * e;
  Eigen::Matrix<double, 6, 6> A = Jw * Jw.transpose();
  A.diagonal().array() += damping * damping * rotation_weight * rotation_weight;
  return Jw.transpose() * A.ldlt().solve(ew);
}

}  // namespace

Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = to.translation() - from.translation();
  const Eigen::AngleAxisd aa(to.linear() * from.linear().transpose());
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

IkResult solve_ik(const KinematicChain& chain, const Eigen::Isometry3d& T_base_target,
                  const JointVector& q_seed, const IkOptions& o) {
  IkResult r;
  r.q = chain.clamp_to_limits(q_seed);
  for (r.iterations = 0; r.iterations < o.max_iterations; ++r.iterations) {
    const auto e = pose_error(chain.forward(r.q), T_base_target);
    r.position_error_mm = e.head<3>().norm();
    r.rotation_error_rad = e.tail<3>().norm();
    if (r.position_error_mm <= o.position_tolerance_mm &&
        r.rotation_error_rad <= o.rotation_tolerance_rad) {
      r.converged = true;
      return r;
    }
    JointVector dq = dls(chain.jacobian(r.q), e, o.damping, o.rotation_weight_mm);
    const double biggest = dq.cwiseAbs().maxCoeff();
    if (biggest > o.max_step_rad) dq *= o.max_step_rad / biggest;
    r.q = chain.clamp_to_limits(r.q + dq);
  }
  const auto e = pose_error(chain.forward(r.q), T_base_target);
  r.position_error_mm = e.head<3>().norm();
  r.rotation_error_rad = e.tail<3>().norm();
  r.converged = r.position_error_mm <= o.position_tolerance_mm &&
                r.rotation_error_rad <= o.rotation_tolerance_rad;
  return r;
}

JointVector ik_step(const KinematicChain& chain, const JointVector& q,
                    const Eigen::Isometry3d& T_base_target, double dt_s, double velocity_scale,
                    double damping) {
  const auto e = pose_error(chain.forward(q), T_base_target);
  JointVector dq = dls(chain.jacobian(q), e, damping, 100.0);
  double scale = 1.0;
  for (int i = 0; i < chain.dof(); ++i) {
    const double limit =
        velocity_scale * chain.joints()[static_cast<size_t>(i)].max_velocity_rad_s * dt_s;
    if (std::abs(dq[i]) > limit) scale = std::min(scale, limit / std::abs(dq[i]));
  }
  return chain.clamp_to_limits(q + scale * dq);
}

}  // namespace cranio::robot
