// Turning a session's tool about its own axis for the arm's joint margins, at arming.
//
// The plan fixes the burr's turn about the spindle axis by a convention (the window's frame);
// the burr is round, so that turn is free. Where the convention starts the arm's last joint
// near its end (the headsq frontal site: joint 7 at its limit 8 s into T_mod), the session's
// paths are turned by the ψ that keeps the joints furthest from the guard's limits along
// approach, T_main and T_aux (robot/tool_twist.h). ψ = 0 whenever its margin is ≥ 20°, so most
// sessions run the plan's frames unchanged.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "robot/tool_twist.h"
#include "session/session_setup.h"

namespace cranio::session {

// Chooses ψ for `setup` (its paths in the model frame, its T_base_model and joint limits) with
// the cell's robot and the hardware's tool, and turns setup->main_path and aux_path by it.
// Never refuses: a path no ψ keeps inside the limits runs as planned and the guard faults it
// (a safe stop) where it would leave them; the caller warns with tool_twist_warning.
// The approach is taken to start 20 mm above `window_center_model_mm` along the window axis, in
// T_main's first frame (where the simulator starts; a real arm is brought there).
robot::ToolTwist turn_tool_for_joint_margins(SessionSetup* setup, const std::string& urdf_text,
                                             const Eigen::Isometry3d& T_flange_tcp,
                                             const Eigen::Vector3d& window_center_model_mm);

// The session record's view of a twist: ψ and the margins, in degrees.
nlohmann::json tool_twist_json(const robot::ToolTwist& twist);
// A warning for the session's creator when even the best ψ leaves a joint within 5° of its
// limit (or the inverse kinematics lost the path); empty otherwise.
std::string tool_twist_warning(const robot::ToolTwist& twist);

}  // namespace cranio::session
