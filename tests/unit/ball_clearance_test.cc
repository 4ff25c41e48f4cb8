// The ball's clearance over the planned inner surface (planning/ball_clearance.h): where the
// tool leans or the inner surface slopes across the groove, the tip on the inner contour puts
// the ball's underside or side below it. Reproduced first with the clearance off, then fixed.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "geometry/triangle_mesh.h"
#include "planning/ball_clearance.h"
#include "planning/plan_abi.h"
#include "planning/plan_json.h"
#include "planning/planner.h"
#include "slab_mesh.h"

namespace cranio::planning {
namespace {

using geometry::TriangleMesh;

// A slab: top face z = +3 facing +z, bottom face z = −3 + tan(slope)·x facing −z.
TriangleMesh slab(double slope_deg) {
  return testing::slab_mesh(30, 41, 3.0, -3.0, std::tan(slope_deg * M_PI / 180));
}

PlanRequest slab_request(double radius_mm, bool clearance) {
  PlanRequest r;
  r.center_mm = {0, 0, 3};
  r.axis = Eigen::Vector3d::UnitZ();
  r.radius_mm = radius_mm;
  r.depth_per_turn_mm = 0.7;
  r.ball_clearance = clearance;
  return r;
}

Eigen::Vector3d ball_centre(const Waypoint& w, double r) {
  return w.position_mm - r * (w.orientation * Eigen::Vector3d::UnitY());
}

// Signed distance of the ball's centre above the plane z = −3 + k·x (along its unit normal).
double above_plane_mm(const Eigen::Vector3d& c, double slope_deg) {
  const double k = std::tan(slope_deg * M_PI / 180);
  return (c.z() - (-3.0 + k * c.x())) / std::sqrt(1 + k * k);
}

TEST(InnerSurfaceRings, BlendsBetweenRingsAndRoundTheSeamAndClampsOutside) {
  InnerSurfaceRings rings;
  std::vector<ContourSample> a, b;
  const int m = 36;
  for (int j = 0; j < m; ++j) {
    const double phi = 2 * M_PI * j / m;
    a.push_back({phi, 4, -1.0, Eigen::Vector3d::Zero(), false});
    b.push_back({phi, 6, -3.0 + 0.5 * std::cos(phi), Eigen::Vector3d::Zero(), false});
  }
  rings.add(6, b);
  rings.add(4, a);  // any order
  EXPECT_NEAR(rings.z_at(5, 0), 0.5 * (-1.0 + -2.5), 1e-12);
  // Across the seam, from either side.
  EXPECT_NEAR(rings.z_at(6, -1e-9), rings.z_at(6, 2 * M_PI - 1e-9), 1e-9);
  EXPECT_NEAR(rings.z_at(6, M_PI), -3.5, 1e-12);
  EXPECT_NEAR(rings.z_at(1, 0.3), -1.0, 1e-12);   // inside the smallest ring: its height
  EXPECT_NEAR(rings.z_at(9, M_PI), -3.5, 1e-12);  // outside the largest: its height
  EXPECT_THROW(rings.add(8, std::vector<ContourSample>(10, a.front())), std::invalid_argument);
}

TEST(BallClearance, OnAFlatPlateTheLeaningBallWasBelowTheInnerSurfaceAndNowTouchesIt) {
  const TriangleMesh mesh = slab(0);
  const double r = 2.0;
  // The defect: the tool leans 90° − θ off n̂ (15° at θ = 75°), so with the tip on the inner
  // contour the ball's lowest point is r(1 − cos 15°) = 0.07 mm below it.
  const PlanResult tip = plan(mesh, slab_request(8, false));
  double deepest = 1e9;
  for (const auto& w : tip.aux_path) deepest = std::min(deepest, ball_centre(w, r).z() - r);
  EXPECT_LT(deepest, -3.0 - 0.05);

  const PlanResult ball = plan(mesh, slab_request(8, true));
  ASSERT_EQ(ball.aux_path.size(), tip.aux_path.size());
  for (size_t k = 0; k < ball.aux_path.size(); ++k) {
    const auto& w = ball.aux_path[k];
    EXPECT_NEAR(ball_centre(w, r).z() - r, -3.0, 0.005) << "waypoint " << k;
    const double lean =
        std::acos((w.orientation * Eigen::Vector3d::UnitY()).dot(-Eigen::Vector3d::UnitZ()));
    EXPECT_NEAR(w.position_mm.z() - tip.aux_path[k].position_mm.z(), r * (1 - std::cos(lean)),
                0.005);
  }
  EXPECT_GT(ball.clearance_aux_max_mm, 0.05);
  EXPECT_LT(ball.clearance_aux_max_mm, 0.1);
  EXPECT_TRUE(ball.warnings.empty());
  // T_main is raised only where it comes to the inner surface: its start is untouched.
  EXPECT_EQ(ball.main_path.front().position_mm, tip.main_path.front().position_mm);
}

TEST(BallClearance, OverAnInnerSurfaceSlopingAcrossTheGrooveTheBallTouchesItEverywhere) {
  const double slope_deg = 20, r = 2.0;
  const TriangleMesh mesh = slab(slope_deg);
  // The defect: the ball's side is through the sloping underside by up to r(1/cos s − 1) and
  // more where the tool leans downhill.
  const PlanResult tip = plan(mesh, slab_request(6, false));
  double closest = 1e9;
  for (const auto& w : tip.aux_path)
    closest = std::min(closest, above_plane_mm(ball_centre(w, r), slope_deg));
  EXPECT_LT(closest, r - 0.1);

  const PlanResult ball = plan(mesh, slab_request(6, true));
  for (const auto& w : ball.aux_path)
    EXPECT_NEAR(above_plane_mm(ball_centre(w, r), slope_deg), r, 0.02) << "φ " << w.phi_rad;
  for (const auto& w : ball.main_path)
    EXPECT_GE(above_plane_mm(ball_centre(w, r), slope_deg), r - 0.02) << "φ " << w.phi_rad;
  for (size_t k = 1; k < ball.aux_path.size(); ++k)  // still a smooth path
    EXPECT_LT((ball.aux_path[k].position_mm - ball.aux_path[k - 1].position_mm).norm(), 0.6);
}

TEST(BallClearance, RaisesArePlannedFiguresAndTheSwitchIsAPlanField) {
  const PlanResult ball = plan(slab(20), slab_request(6, true));
  const auto j = result_to_json(ball, slab_request(6, true));
  EXPECT_GT(j["ball_clearance"]["aux_max_mm"].get<double>(), 0.1);
  EXPECT_GE(j["ball_clearance"]["aux_max_mm"].get<double>(),
            j["ball_clearance"]["aux_mean_mm"].get<double>());
  EXPECT_EQ(j["request"]["ball_clearance"], true);
  nlohmann::json req = {{"center_mm", {0, 0, 3}}, {"axis", {0, 0, 1}}, {"ball_clearance", false}};
  EXPECT_FALSE(request_from_json(req).ball_clearance);
  req["ball_clearance"] = 1;
  try {
    request_from_json(req);
    FAIL() << "a number for ball_clearance was accepted";
  } catch (const PlanError& e) {
    EXPECT_NE(std::string(e.what()).find("ball_clearance"), std::string::npos) << e.what();
  }
}

TEST(BallClearance, EachWaypointCarriesItsRaiseAndPlansStoredWithoutTheColumnStillLoad) {
  const PlanResult ball = plan(slab(20), slab_request(6, true));
  auto table = result_to_json(ball, slab_request(6, true))["aux"];
  ASSERT_EQ(table["columns"].back(), "clearance_mm");
  const auto back = waypoints_from_json(table);
  ASSERT_EQ(back.size(), ball.aux_path.size());
  double largest = 0;
  for (size_t k = 0; k < back.size(); ++k) {
    EXPECT_DOUBLE_EQ(back[k].clearance_mm, ball.aux_path[k].clearance_mm);
    largest = std::max(largest, back[k].clearance_mm);
  }
  EXPECT_DOUBLE_EQ(largest, ball.clearance_aux_max_mm);
  // A plan stored before the column existed: its points were not raised.
  table["columns"].erase(table["columns"].size() - 1);
  for (auto& row : table["rows"]) row.erase(row.size() - 1);
  const auto old = waypoints_from_json(table);
  ASSERT_EQ(old.size(), back.size());
  EXPECT_EQ(old.front().clearance_mm, 0.0);
  EXPECT_EQ(old.front().position_mm, back.front().position_mm);
  table["columns"].erase(table["columns"].size() - 1);
  EXPECT_THROW(waypoints_from_json(table), PlanError);
}

TEST(BallClearance, TheExecutorAbiCarriesTheRaiseInMicrometres) {
  Waypoint w{};
  w.position_mm = Eigen::Vector3d::Zero();
  w.orientation = Eigen::Quaterniond::Identity();
  w.clearance_mm = 0.1234;
  Waypoint flat = w;
  flat.clearance_mm = 0;
  const auto abi = to_abi({w, flat});
  EXPECT_EQ(abi[0].clearance_um, 123);
  EXPECT_EQ(abi[1].clearance_um, 0);  // what a 1.4 planner left in the reserved field
}

}  // namespace
}  // namespace cranio::planning
