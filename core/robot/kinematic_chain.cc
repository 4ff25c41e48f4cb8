#include "robot/kinematic_chain.h"

#include <urdf_parser/urdf_parser.h>

#include <algorithm>

namespace cranio::robot {
namespace {

constexpr double kMmPerM = 1000.0;

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  T.translation() = kMmPerM * Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

}  // namespace

KinematicChain KinematicChain::from_urdf(const std::string& urdf_xml, const std::string& base_link,
                                         const std::string& tip_link) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) throw KinematicsError("the robot description is not valid URDF");
  if (!model->getLink(base_link)) throw KinematicsError("URDF has no link '" + base_link + "'");
  urdf::LinkConstSharedPtr link = model->getLink(tip_link);
  if (!link) throw KinematicsError("URDF has no link '" + tip_link + "'");
  // Walk from the tip to the base, then reverse.
  std::vector<urdf::JointConstSharedPtr> path;
  while (link->name != base_link) {
    if (!link->parent_joint)
      throw KinematicsError("'" + tip_link + "' is not below '" + base_link + "'");
    path.push_back(link->parent_joint);
    link = model->getLink(link->parent_joint->parent_link_name);
  }
  std::reverse(path.begin(), path.end());
  KinematicChain chain;
  Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();  // fixed joints not yet attached
  for (const auto& j : path) {
    const Eigen::Isometry3d T = pending * to_isometry(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) {
      pending = T;
      continue;
    }
    if (j->type != urdf::Joint::REVOLUTE)
      throw KinematicsError("joint '" + j->name + "' is not revolute or fixed");
    if (chain.dof() == kMaxJoints) throw KinematicsError("more than 7 revolute joints");
    if (!j->limits) throw KinematicsError("joint '" + j->name + "' has no limits");
    chain.joints_.push_back({j->name, T,
                             Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z).normalized(),
                             j->limits->lower, j->limits->upper, j->limits->velocity});
    pending = Eigen::Isometry3d::Identity();
  }
  if (chain.joints_.empty()) throw KinematicsError("no revolute joint between the links");
  chain.T_last_flange_ = pending;
  return chain;
}

Eigen::Isometry3d KinematicChain::forward(const JointVector& q) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < dof(); ++i) {
    const Joint& j = joints_[static_cast<size_t>(i)];
    T = T * j.T_parent_joint * Eigen::AngleAxisd(q[i], j.axis);
  }
  return T * T_last_flange_ * T_flange_tcp_;
}

Jacobian KinematicChain::jacobian(const JointVector& q) const {
  Jacobian J(6, dof());
  Eigen::Matrix<double, 3, kMaxJoints> origins, axes;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < dof(); ++i) {
    const Joint& j = joints_[static_cast<size_t>(i)];
    T = T * j.T_parent_joint;
    origins.col(i) = T.translation();
    axes.col(i) = T.linear() * j.axis;
    T = T * Eigen::AngleAxisd(q[i], j.axis);
  }
  const Eigen::Vector3d tip = (T * T_last_flange_ * T_flange_tcp_).translation();
  for (int i = 0; i < dof(); ++i) {
    J.block<3, 1>(0, i) = axes.col(i).cross(tip - origins.col(i));
    J.block<3, 1>(3, i) = axes.col(i);
  }
  return J;
}

bool KinematicChain::within_limits(const JointVector& q, double tolerance_rad) const {
  for (int i = 0; i < dof(); ++i) {
    const Joint& j = joints_[static_cast<size_t>(i)];
    if (q[i] < j.lower_rad - tolerance_rad || q[i] > j.upper_rad + tolerance_rad) return false;
  }
  return true;
}

JointVector KinematicChain::clamp_to_limits(const JointVector& q) const {
  JointVector out = q;
  for (int i = 0; i < dof(); ++i) {
    const Joint& j = joints_[static_cast<size_t>(i)];
    out[i] = std::clamp(q[i], j.lower_rad, j.upper_rad);
  }
  return out;
}

}  // namespace cranio::robot
