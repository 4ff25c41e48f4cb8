// The groove's floor per angle: the deepest the tip has been, and what rang under it there.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "execution/groove_floor.h"

namespace cranio::execution {
namespace {

Eigen::Vector3d at(double deg, double z) {
  const double a = deg * M_PI / 180;
  return {5 * std::cos(a), 5 * std::sin(a), z};
}

GrooveFloor fresh() {
  ContourAngle frame;
  frame.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  GrooveFloor f;
  f.reset(frame);
  return f;
}

TEST(GrooveFloor, AnAngleNeverReachedIsNotAboveAnyFloor) {
  const GrooveFloor f = fresh();
  EXPECT_EQ(f.above_mm(at(30, -2)), 0.0);
  EXPECT_TRUE(std::isinf(f.bone_under_mm(at(30, -2))));
}

TEST(GrooveFloor, KeepsTheDeepestPointPerAngleAndWhatRangThere) {
  GrooveFloor f = fresh();
  f.reach(at(31, -1.0), 3.0);
  f.reach(at(32, -2.0), 2.0);
  f.reach(at(33, -1.5), 1.0);  // above the floor: says nothing about what is under it
  EXPECT_NEAR(f.above_mm(at(31, -1.5)), 0.5, 1e-12);
  EXPECT_NEAR(f.above_mm(at(31, -2.5)), -0.5, 1e-12);
  EXPECT_NEAR(f.bone_under_mm(at(34, 0)), 2.0, 1e-12);
  // Within kAtFloorMm of the floor the smallest estimate is kept; a deeper floor forgets it.
  f.reach(at(32, -2.0 + 0.5 * GrooveFloor::kAtFloorMm), 1.5);
  EXPECT_NEAR(f.bone_under_mm(at(32, 0)), 1.5, 1e-12);
  f.reach(at(32, -2.5));
  EXPECT_TRUE(std::isinf(f.bone_under_mm(at(32, 0)))) << "no ring heard at the new floor";
  // Another angle's bin is its own.
  EXPECT_EQ(f.above_mm(at(200, -1)), 0.0);
}

}  // namespace
}  // namespace cranio::execution
