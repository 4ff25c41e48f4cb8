// CranioPose (the plugin ABI's mm + wxyz pose) to and from Eigen, in one place.
#pragma once

#include <cranio/plugin.h>

#include <Eigen/Geometry>

namespace cranio::robot {

inline Eigen::Isometry3d from_abi(const CranioPose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.quaternion_wxyz[0], p.quaternion_wxyz[1], p.quaternion_wxyz[2],
                                  p.quaternion_wxyz[3])
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position_mm[0], p.position_mm[1], p.position_mm[2]);
  return T;
}

inline CranioPose to_abi(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation();
  return {{t.x(), t.y(), t.z()}, {q.w(), q.x(), q.y(), q.z()}};
}

}  // namespace cranio::robot
