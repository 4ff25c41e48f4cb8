// Plan waypoints as the executor ABI takes them (CranioWaypoint, model frame).
#pragma once

#include <cranio/plugin.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "planning/plan_types.h"
#include "robot/abi_pose.h"

namespace cranio::planning {

inline std::vector<CranioWaypoint> to_abi(const std::vector<Waypoint>& path) {
  std::vector<CranioWaypoint> out;
  out.reserve(path.size());
  for (const auto& w : path) {
    CranioWaypoint c{};
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = w.orientation.toRotationMatrix();
    T.translation() = w.position_mm;
    c.pose = robot::to_abi(T);
    c.phi_rad = w.phi_rad;
    c.alpha = w.alpha;
    c.progress = w.progress;
    c.turn = w.turn;
    c.clearance_um = static_cast<int32_t>(std::lround(std::clamp(w.clearance_mm, 0.0, 1e3) * 1e3));
    out.push_back(c);
  }
  return out;
}

}  // namespace cranio::planning
