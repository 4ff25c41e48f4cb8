#include "session/tool_twist_setup.h"

#include <cmath>
#include <cstdio>

#include "robot/cell_layout.h"

namespace cranio::session {
namespace {

constexpr double kRadToDeg = 180 / 3.14159265358979323846;

Eigen::Isometry3d pose_of(const planning::Waypoint& w) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = w.orientation.normalized().toRotationMatrix();
  T.translation() = w.position_mm;
  return T;
}

}  // namespace

robot::ToolTwist turn_tool_for_joint_margins(SessionSetup* setup, const std::string& urdf_text,
                                             const Eigen::Isometry3d& T_flange_tcp,
                                             const Eigen::Vector3d& window_center_model_mm) {
  if (setup->main_path.empty()) return {};
  auto chain = robot::KinematicChain::from_urdf(urdf_text, "link_0", "link_ee");
  chain.set_tool(T_flange_tcp);
  std::vector<Eigen::Isometry3d> path_base;
  path_base.reserve(setup->main_path.size() + setup->aux_path.size() + 1);
  const Eigen::Vector3d n_base = setup->limits.depth_axis;
  Eigen::Isometry3d above = setup->T_base_model * pose_of(setup->main_path.front());
  above.translation() = setup->T_base_model * window_center_model_mm + 20 * n_base;
  path_base.push_back(above);
  for (const auto* path : {&setup->main_path, &setup->aux_path})
    for (const auto& w : *path) path_base.push_back(setup->T_base_model * pose_of(w));
  const robot::ToolTwist twist = robot::choose_tool_twist(
      chain, path_base, setup->limits.joint_limit_rad, robot::ready_pose());
  if (twist.psi_rad != 0) {
    const Eigen::Quaterniond turn(Eigen::AngleAxisd(twist.psi_rad, Eigen::Vector3d::UnitY()));
    for (auto* path : {&setup->main_path, &setup->aux_path})
      for (auto& w : *path) w.orientation = (w.orientation * turn).normalized();
  }
  return twist;
}

nlohmann::json tool_twist_json(const robot::ToolTwist& t) {
  auto deg = [](double rad) {
    return std::isfinite(rad) ? nlohmann::json(rad * kRadToDeg) : nullptr;
  };
  return {{"psi_deg", deg(t.psi_rad)},
          {"joint_margin_deg", deg(t.margin_rad)},
          {"joint_margin_untwisted_deg", deg(t.margin_untwisted_rad)},
          {"closest_joint", t.joint < 0 ? nlohmann::json(nullptr) : nlohmann::json(t.joint + 1)}};
}

std::string tool_twist_warning(const robot::ToolTwist& t) {
  if (!std::isfinite(t.margin_rad))
    return "the arm's inverse kinematics lost the planned path at every turn of the tool: the "
           "session may end in a joint-limit fault";
  if (t.margin_rad >= 5 / kRadToDeg) return {};
  char text[200];
  std::snprintf(text, sizeof text,
                "the planned path comes within %.1f deg of joint %d's limit at the best turn of "
                "the tool (%.0f deg): the session may end in a joint-limit fault",
                t.margin_rad * kRadToDeg, t.joint + 1, t.psi_rad * kRadToDeg);
  return text;
}

}  // namespace cranio::session
