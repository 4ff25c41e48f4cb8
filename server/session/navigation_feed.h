// What a live session tells a navigation system (3D Slicer over OpenIGTLink, see
// server/igtl/): its plan once armed, the tool pose every cycle, its state and its events.
//
// Every call comes from a session's own threads — the REST worker that arms it, its telemetry
// pump — never from the control thread, and must return at once: a feed copies what it needs
// under a short lock and does its network work on threads of its own. A feed moves nothing.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "planning/plan_types.h"

namespace cranio::session {

class NavigationFeed {
 public:
  virtual ~NavigationFeed() = default;
  // The session is armed: its trajectories (model frame) and where the model is in the base.
  virtual void plan(int64_t session_id, const std::vector<planning::Waypoint>& main_path,
                    const std::vector<planning::Waypoint>& aux_path,
                    const Eigen::Isometry3d& T_base_model) = 0;
  // The measured tool tip in the base frame: x y z mm, qw qx qy qz.
  virtual void tool(int64_t session_id, const std::array<double, 7>& tcp_base) = 0;
  virtual void state(int64_t session_id, const std::string& state, const std::string& reason) = 0;
  virtual void event(int64_t session_id, const std::string& type,
                     const nlohmann::json& details) = 0;
  // The session's record is closed; no further pose follows.
  virtual void ended(int64_t session_id) = 0;
};

}  // namespace cranio::session
