// A serial chain of revolute joints read from URDF (the LBR iiwa 14 R820 in
// ../shared/data/robot/iiwa14.urdf), with forward kinematics and the geometric Jacobian.
//
// Units: mm and rad (URDF's metres are converted on reading). Frames: `base` is the chain's
// root link, `flange` its tip link; an optional T_flange_tcp gives the tool centre point.
// Computation uses fixed-capacity Eigen types (at most kMaxJoints columns), so FK, the
// Jacobian and the IK step below allocate nothing: they may run in the control thread.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <stdexcept>
#include <string>
#include <vector>

namespace cranio::robot {

constexpr int kMaxJoints = 7;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxJoints>;  // rows: v (mm), ω

struct Joint {
  std::string name;
  Eigen::Isometry3d T_parent_joint;  // fixed transform before the joint's rotation, mm
  Eigen::Vector3d axis;              // unit, in the joint frame
  double lower_rad, upper_rad;
  double max_velocity_rad_s;
};

class KinematicsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class KinematicChain {
 public:
  // Parses URDF text and keeps the revolute joints from `base_link` to `tip_link`; fixed
  // joints on the way are folded into the next joint's transform. Throws KinematicsError.
  static KinematicChain from_urdf(const std::string& urdf_xml, const std::string& base_link,
                                  const std::string& tip_link);

  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<Joint>& joints() const { return joints_; }
  void set_tool(const Eigen::Isometry3d& T_flange_tcp) { T_flange_tcp_ = T_flange_tcp; }
  const Eigen::Isometry3d& tool() const { return T_flange_tcp_; }

  // T_base_tcp (the tool if set, else the flange).
  Eigen::Isometry3d forward(const JointVector& q) const;
  // Geometric Jacobian of the TCP in the base frame: [v; ω] = J q̇.
  Jacobian jacobian(const JointVector& q) const;
  bool within_limits(const JointVector& q, double tolerance_rad = 1e-9) const;
  JointVector clamp_to_limits(const JointVector& q) const;

 private:
  std::vector<Joint> joints_;
  Eigen::Isometry3d T_last_flange_ = Eigen::Isometry3d::Identity();  // fixed joints after the last
  Eigen::Isometry3d T_flange_tcp_ = Eigen::Isometry3d::Identity();
};

}  // namespace cranio::robot
