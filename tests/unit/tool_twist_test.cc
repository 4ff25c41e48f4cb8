// The tool's turn about its own axis chosen for joint margins (robot/tool_twist.h): a path that
// starts the last joint near its end gets turned, a comfortable one is left alone.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "robot/cell_layout.h"
#include "robot/inverse_kinematics.h"
#include "robot/tool_twist.h"

namespace cranio::robot {
namespace {

constexpr double kDeg = M_PI / 180;

KinematicChain iiwa_with_spindle() {
  std::ifstream in(CRANIO_SHARED_DATA "/robot/iiwa14.urdf");
  std::ostringstream s;
  s << in.rdbuf();
  auto chain = KinematicChain::from_urdf(s.str(), "link_0", "link_ee");
  chain.set_tool(spindle_tool(150));
  return chain;
}

// A 10 mm straight line sideways from the pose the arm has at q, the tool frame kept.
std::vector<Eigen::Isometry3d> line_from(const KinematicChain& chain, const JointVector& q) {
  std::vector<Eigen::Isometry3d> path;
  const Eigen::Isometry3d start = chain.forward(q);
  for (int i = 0; i <= 20; ++i) {
    Eigen::Isometry3d T = start;
    T.translation() += Eigen::Vector3d(0, 0.5 * i, 0);
    path.push_back(T);
  }
  return path;
}

std::vector<double> guard_limits(const KinematicChain& chain) {
  std::vector<double> out;
  for (const auto& j : chain.joints()) out.push_back(j.upper_rad - 1 * kDeg);
  return out;
}

TEST(ToolTwist, TurnsAPathThatStartsTheLastJointAtItsEnd) {
  const auto chain = iiwa_with_spindle();
  JointVector q = ready_pose();
  q[6] = 172 * kDeg;  // 2° inside the guard's 174°
  const auto path = line_from(chain, q);
  const ToolTwist t = choose_tool_twist(chain, path, guard_limits(chain), ready_pose());
  EXPECT_LT(t.margin_untwisted_rad, 20 * kDeg);  // the IK may find a less cramped posture
  EXPECT_NE(t.psi_rad, 0.0);
  EXPECT_GT(t.margin_rad, 20 * kDeg) << "joint " << t.joint + 1;
  // The turned path is what the arm can follow with that margin, and the burr's axis and tip
  // are the same as planned.
  JointVector qi = ready_pose();
  for (const auto& T : path) {
    const Eigen::Isometry3d Tt = twisted(T, t.psi_rad);
    EXPECT_LT((Tt.translation() - T.translation()).norm(), 1e-9);
    EXPECT_LT((Tt.linear().col(1) - T.linear().col(1)).norm(), 1e-9);
    const IkResult ik = solve_ik(chain, Tt, qi);
    ASSERT_TRUE(ik.converged);
    qi = ik.q;
    EXPECT_LT(std::abs(qi[6]), (174 - 19) * kDeg);
  }
}

TEST(ToolTwist, LeavesAComfortablePathAlone) {
  const auto chain = iiwa_with_spindle();
  const auto path = line_from(chain, ready_pose());
  const ToolTwist t = choose_tool_twist(chain, path, guard_limits(chain), ready_pose());
  EXPECT_EQ(t.psi_rad, 0.0);
  EXPECT_GE(t.margin_rad, 20 * kDeg);
  EXPECT_EQ(t.margin_rad, t.margin_untwisted_rad);
}

TEST(ToolTwist, AnUnreachablePathHasNoMarginAndKeepsThePlan) {
  const auto chain = iiwa_with_spindle();
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3000, 0, 0);  // beyond the arm's 1.4 m reach
  const ToolTwist t = choose_tool_twist(chain, {far}, guard_limits(chain), ready_pose());
  EXPECT_EQ(t.psi_rad, 0.0);
  EXPECT_FALSE(std::isfinite(t.margin_rad));
  EXPECT_EQ(t.joint, -1);
}

TEST(ToolTwist, AnEmptyPathIsNoTurn) {
  const auto chain = iiwa_with_spindle();
  const ToolTwist t = choose_tool_twist(chain, {}, guard_limits(chain), ready_pose());
  EXPECT_EQ(t.psi_rad, 0.0);
}

// The perception was trained on wrenches in the plan's tool frame: measured in the turned
// frame, untwist_wrench gives back exactly what the unturned tool would have read.
TEST(ToolTwist, TheTurnedWrenchReadsAsInThePlansFrame) {
  const Eigen::Matrix3d R_plan =
      (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  const Eigen::Vector3d f_base(3.0, -1.5, 12.0), m_base(40.0, 5.0, -7.0);
  for (const double psi : {-M_PI / 2, 0.3, M_PI}) {
    const Eigen::Matrix3d R_turned = R_plan * Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitY());
    double w[12];
    Eigen::Map<Eigen::Vector3d> f_meas(w), m_meas(w + 3);
    f_meas = R_turned.transpose() * f_base;
    m_meas = R_turned.transpose() * m_base;
    for (int k = 0; k < 6; ++k) w[6 + k] = w[k];  // a second sample, turned in place
    double out[12];
    untwist_wrench(w, out, 1, psi);
    untwist_wrench(w + 6, w + 6, 1, psi);
    const Eigen::Vector3d f_plan = R_plan.transpose() * f_base,
                          m_plan = R_plan.transpose() * m_base;
    for (const double* o : {static_cast<const double*>(out), static_cast<const double*>(w + 6)}) {
      EXPECT_LT((Eigen::Map<const Eigen::Vector3d>(o) - f_plan).norm(), 1e-9) << psi;
      EXPECT_LT((Eigen::Map<const Eigen::Vector3d>(o + 3) - m_plan).norm(), 1e-9) << psi;
    }
  }
}

}  // namespace
}  // namespace cranio::robot
