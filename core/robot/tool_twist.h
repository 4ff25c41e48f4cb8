// The turn of a round tool about its own axis, chosen for the arm's joint margins.
//
// A burr cuts the same whatever its turn about the spindle axis (TCP y), so a plan fixes that
// turn only by a convention (the window's frame). For some sites and placements that
// convention starts the last joint of a 7-axis arm near its end, and a path that then turns a
// few degrees more ends in a joint-limit fault mid-cut. choose_tool_twist follows the whole
// path with inverse kinematics, as the servo would, for a set of twists ψ and returns the one
// that keeps every joint furthest from its limit.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "robot/kinematic_chain.h"

namespace cranio::robot {

struct ToolTwist {
  double psi_rad = 0;               // turn about the TCP's y axis: R' = R · Rot_y(ψ)
  double margin_rad = 0;            // least distance of any joint to its limit along the path
  double margin_untwisted_rad = 0;  // the same with ψ = 0 (negative: the path is not reachable)
  int joint = -1;                   // which joint is closest (0-based), -1 if none reachable
};

struct ToolTwistOptions {
  double keep_if_margin_rad = 20 * 3.14159265358979323846 / 180;  // ψ = 0 is good enough
  int candidates = 24;     // ψ in equal steps over a full turn
  double sample_mm = 2.0;  // path samples at least this far apart (and every turn of 10°)
};

// `path_base` is the tool's poses in the base frame in the order they are driven (the approach
// start first). `limits_rad`: per joint, the symmetric limit the guard enforces (smaller of it
// and the chain's own). The IK starts from `q_seed` (the arm's start configuration) and is
// warm-started sample to sample. Deterministic; never throws; an empty path returns ψ = 0.
ToolTwist choose_tool_twist(const KinematicChain& chain,
                            const std::vector<Eigen::Isometry3d>& path_base,
                            const std::vector<double>& limits_rad, const JointVector& q_seed,
                            const ToolTwistOptions& options = {});

// The pose turned by ψ about its own y axis.
Eigen::Isometry3d twisted(const Eigen::Isometry3d& T_base_tcp, double psi_rad);

// Wrench samples (Fx Fy Fz Tx Ty Tz each, in the TCP frame) measured with the tool turned by ψ,
// as they would read in the plan's unturned frame: force and moment turned by Rot_y(ψ). The
// perception was trained in the plan's frame; turned, its x and z inputs would be someone
// else's. `in` and `out` may be the same. No allocation (control thread).
void untwist_wrench(const double* in, double* out, uint64_t count, double psi_rad);

}  // namespace cranio::robot
