// LBR iiwa 14 R820 kinematics from the shared URDF: FK, Jacobian, IK and the servo step.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "robot/inverse_kinematics.h"
#include "robot/kinematic_chain.h"

namespace cranio::robot {
namespace {

KinematicChain iiwa() {
  std::ifstream in(CRANIO_SHARED_DATA "/robot/iiwa14.urdf");
  std::ostringstream s;
  s << in.rdbuf();
  return KinematicChain::from_urdf(s.str(), "link_0", "link_ee");
}

JointVector random_q(const KinematicChain& c, std::mt19937& rng, double margin = 0.2) {
  JointVector q(c.dof());
  for (int i = 0; i < c.dof(); ++i) {
    const auto& j = c.joints()[static_cast<size_t>(i)];
    q[i] = std::uniform_real_distribution<double>(j.lower_rad + margin, j.upper_rad - margin)(rng);
  }
  return q;
}

TEST(Kinematics, ReadsSevenJointsWithTheDatasheetLimits) {
  const auto c = iiwa();
  ASSERT_EQ(c.dof(), 7);
  EXPECT_EQ(c.joints()[0].name, "A1");
  EXPECT_NEAR(c.joints()[1].upper_rad, 120.0 * M_PI / 180, 1e-9);
  EXPECT_NEAR(c.joints()[6].upper_rad, 175.0 * M_PI / 180, 1e-9);
  EXPECT_NEAR(c.joints()[0].max_velocity_rad_s, 85.0 * M_PI / 180, 1e-9);
  EXPECT_NEAR(c.joints()[6].max_velocity_rad_s, 135.0 * M_PI / 180, 1e-9);
}

TEST(Kinematics, StretchedArmReachesTheSumOfTheLinkLengths) {
  const auto c = iiwa();
  const auto T = c.forward(JointVector::Zero(7));
  // 0.36 + 0.42 + 0.40 + 0.126 m, straight up from link_0.
  EXPECT_NEAR(T.translation().x(), 0.0, 1e-9);
  EXPECT_NEAR(T.translation().y(), 0.0, 1e-9);
  EXPECT_NEAR(T.translation().z(), 1306.0, 1e-9);
  EXPECT_TRUE(T.linear().isIdentity(1e-12));
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  auto c = iiwa();
  c.set_tool(Eigen::Isometry3d(Eigen::Translation3d(0, 0, 150)));
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const JointVector q = random_q(c, rng);
    const Jacobian J = c.jacobian(q);
    const double h = 1e-6;
    for (int i = 0; i < 7; ++i) {
      JointVector qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Eigen::Vector3d v =
          (c.forward(qp).translation() - c.forward(qm).translation()) / (2 * h);
      EXPECT_LT((v - J.block<3, 1>(0, i)).norm(), 1e-4) << "joint " << i;
      const Eigen::Vector3d w = pose_error(c.forward(qm), c.forward(qp)).tail<3>() / (2 * h);
      EXPECT_LT((w - J.block<3, 1>(3, i)).norm(), 1e-5) << "joint " << i;
    }
  }
}

TEST(Kinematics, IkRecoversReachablePosesWithinLimits) {
  auto c = iiwa();
  c.set_tool(Eigen::Isometry3d(Eigen::Translation3d(0, 0, 150)));
  std::mt19937 rng(11);
  int converged = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const JointVector q_true = random_q(c, rng, 0.4);
    JointVector seed = q_true;
    for (int i = 0; i < 7; ++i) seed[i] += std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
    const auto r = solve_ik(c, c.forward(q_true), seed);
    EXPECT_TRUE(c.within_limits(r.q));
    if (r.converged) {
      ++converged;
      EXPECT_LT((c.forward(r.q).translation() - c.forward(q_true).translation()).norm(), 1e-3);
    }
  }
  EXPECT_GE(converged, 48) << "DLS from a nearby seed should almost always converge";
}

TEST(Kinematics, IkReportsAnUnreachableTarget) {
  const auto c = iiwa();
  const Eigen::Isometry3d far(Eigen::Translation3d(3000, 0, 500));
  const auto r = solve_ik(c, far, JointVector::Zero(7));
  EXPECT_FALSE(r.converged);
  EXPECT_GT(r.position_error_mm, 1000);
  EXPECT_TRUE(c.within_limits(r.q));
}

TEST(Kinematics, ServoStepNeverExceedsJointVelocityLimits) {
  const auto c = iiwa();
  JointVector q = JointVector::Zero(7);
  q[1] = 0.5;
  q[3] = -1.0;
  const Eigen::Isometry3d start = c.forward(q);
  const Eigen::Isometry3d target =
      Eigen::Translation3d(200, -150, -300) * start;  // far: must be slowed
  const double dt = 0.01;
  for (int k = 0; k < 300; ++k) {
    const JointVector next = ik_step(c, q, target, dt, 0.5);
    for (int i = 0; i < 7; ++i)
      EXPECT_LE(std::abs(next[i] - q[i]),
                0.5 * c.joints()[static_cast<size_t>(i)].max_velocity_rad_s * dt + 1e-12);
    EXPECT_TRUE(c.within_limits(next));
    q = next;
  }
  EXPECT_LT((c.forward(q).translation() - target.translation()).norm(), 0.5);
}

TEST(Kinematics, BadDescriptionsAreClearErrors) {
  EXPECT_THROW(KinematicChain::from_urdf("<robot", "a", "b"), KinematicsError);
  std::ifstream in(CRANIO_SHARED_DATA "/robot/iiwa14.urdf");
  std::ostringstream s;
  s << in.rdbuf();
  EXPECT_THROW(KinematicChain::from_urdf(s.str(), "link_0", "no_such_link"), KinematicsError);
  EXPECT_THROW(KinematicChain::from_urdf(s.str(), "link_ee", "link_0"), KinematicsError);
}

}  // namespace
}  // namespace cranio::robot
