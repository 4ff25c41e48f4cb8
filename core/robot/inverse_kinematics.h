// Damped-least-squares inverse kinematics with joint position and velocity limits.
//
// solve_ik iterates to a pose (planning, start-up); ik_step is one servo cycle: it moves the
// joints towards a Cartesian target no faster than their velocity limits allow, and never
// outside their position limits. Neither allocates (fixed-capacity Eigen), so ik_step runs in
// the control thread.
#pragma once

#include "robot/kinematic_chain.h"

namespace cranio::robot {

struct IkOptions {
  int max_iterations = 200;
  double position_tolerance_mm = 1e-3;
  double rotation_tolerance_rad = 1e-5;
  double damping = 1e-2;  // λ of (JJᵀ + λ²I)⁻¹; keeps steps bounded near singularities
  double rotation_weight_mm = 100.0;  // 1 rad of orientation error counts as this many mm
  double max_step_rad = 0.2;          // per iteration
};

struct IkResult {
  JointVector q;
  bool converged = false;
  int iterations = 0;
  double position_error_mm = 0;
  double rotation_error_rad = 0;
};

IkResult solve_ik(const KinematicChain& chain, const Eigen::Isometry3d& T_base_target,
                  const JointVector& q_seed, const IkOptions& options = {});

// One cycle of length dt_s from q towards T_base_target; joint speeds are scaled down together
// (the direction is kept) so none exceeds its limit times `velocity_scale`.
JointVector ik_step(const KinematicChain& chain, const JointVector& q,
                    const Eigen::Isometry3d& T_base_target, double dt_s,
                    double velocity_scale = 1.0, double damping = 1e-2);

// The 6-vector [position error (mm); rotation error (rad, axis-angle)] from `from` to `to`.
Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to);

}  // namespace cranio::robot
