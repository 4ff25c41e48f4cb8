// Properties of the dual-contour adaptive spiral planner (paper §IV-A), not snapshots.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "geometry/triangle_mesh.h"
#include "phantom/phantom_skull.h"
#include "planning/inner_surface.h"
#include "planning/plan_json.h"
#include "planning/planner.h"
#include "planning/wall_profile.h"
#include "slab_mesh.h"

namespace cranio::planning {
namespace {

using geometry::TriangleMesh;

// A square plate: top face at z = +d/2 facing +z, bottom at z = -d/2 facing -z.
TriangleMesh plate(double half_width_mm, double thickness_mm, int cells) {
  return testing::slab_mesh(half_width_mm, cells, 0.5 * thickness_mm, -0.5 * thickness_mm);
}

PlanRequest plate_request() {
  PlanRequest r;
  r.center_mm = Eigen::Vector3d::Zero();
  r.axis = Eigen::Vector3d::UnitZ();
  r.radius_mm = 10;
  r.depth_per_turn_mm = 0.7;
  r.waypoint_spacing_mm = 0.5;
  r.ball_clearance = false;  // eqs. (2)–(3) themselves: the tip on the contours
  return r;
}

TEST(Planner, FlatPlateTurnsAreCeilOfThicknessOverPitchAndDepthIsLinearInPhi) {
  const TriangleMesh mesh = plate(40, 6.0, 37);  // odd cell count: wall lines cross edges too
  const PlanRequest req = plate_request();
  const PlanResult r = plan(mesh, req);
  EXPECT_EQ(r.n_turns, static_cast<int>(std::ceil(6.0 / 0.7)));
  EXPECT_NEAR(r.delta_h_mm, 6.0, 1e-9);
  for (const auto& w : r.main_path) {
    const double expected_z = 3.0 - 6.0 * (w.phi_rad - req.phi_start_rad) / r.theta_total_rad;
    EXPECT_NEAR(w.position_mm.z(), expected_z, 1e-6);
    EXPECT_NEAR(Eigen::Vector2d(w.position_mm.x(), w.position_mm.y()).norm(), 10.0, 0.01);
  }
  EXPECT_NEAR(r.main_path.front().position_mm.z(), 3.0, 1e-9);
  EXPECT_NEAR(r.main_path.back().position_mm.z(), -3.0, 1e-9);
  for (const auto& w : r.aux_path) EXPECT_NEAR(w.position_mm.z(), -3.0, 1e-9);
}

TEST(Planner, PlateExpectedTimeIsLengthOverFeed) {
  PlanRequest req = plate_request();
  req.feed_mm_s = 2.0;
  const PlanResult r = plan(plate(40, 5.0, 20), req);
  EXPECT_NEAR(r.expected_time_s, (r.main_length_mm + r.aux_length_mm) / 2.0, 1e-9);
  // A helix of 2πR per turn, slightly longer for its descent.
  EXPECT_GT(r.main_length_mm, r.n_turns * 2 * M_PI * 10 * 0.999);
}

class PhantomPlan : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    phantom::PhantomParams p;
    p.seed = 7;
    skull_ = std::make_unique<phantom::PhantomSkull>(p);
    mesh_ = std::make_unique<TriangleMesh>(skull_->mesh());
  }
  static PlanRequest vault_request() {
    PlanRequest r;
    const Eigen::Vector3d dir = Eigen::Vector3d(0.2, 0.3, 1).normalized();
    r.center_mm = skull_->outer_point_mm(dir);
    r.radius_mm = 12;
    r.depth_per_turn_mm = 0.6;
    r.tilt_rad = 70 * M_PI / 180;
    r.smoothing_sigma_mm = 0;  // exact tilt for the angle check; smoothing tested separately
    return r;
  }
  static inline std::unique_ptr<phantom::PhantomSkull> skull_;
  static inline std::unique_ptr<TriangleMesh> mesh_;
};

TEST_F(PhantomPlan, EveryMainPointLiesBetweenItsOuterAndInnerContour) {
  const PlanRequest req = vault_request();
  const PlanResult r = plan(*mesh_, req);
  const int m = static_cast<int>(r.outer.size());
  for (const auto& w : r.main_path) {
    const Eigen::Vector3d rel = w.position_mm - r.origin_mm;
    const double z = rel.dot(r.n);
    double phi = std::fmod(w.phi_rad, 2 * M_PI);
    if (phi < 0) phi += 2 * M_PI;
    const int j = static_cast<int>(std::round(phi / (2 * M_PI) * m)) % m;
    const int k = (j + 1) % m, l = (j + m - 1) % m;
    const double hi = std::max({r.outer[j].z_mm, r.outer[k].z_mm, r.outer[l].z_mm});
    const double lo = std::min({r.inner[j].z_mm, r.inner[k].z_mm, r.inner[l].z_mm});
    EXPECT_LE(z, hi + 0.05);
    EXPECT_GE(z, lo - 0.05);
  }
}

TEST_F(PhantomPlan, ContoursMatchTheTrueSurfacesAndThicknessIsPlausible) {
  const PlanResult r = plan(*mesh_, vault_request());
  for (size_t j = 0; j < r.outer.size(); j += 10) {
    // The true outer radius along the contour point's direction: mesh facets are within ~0.3 mm.
    const Eigen::Vector3d p = r.outer[j].point_mm;
    EXPECT_NEAR(p.norm(), skull_->outer_radius_mm(p), 0.3);
    const Eigen::Vector3d q = r.inner[j].point_mm;
    EXPECT_NEAR(q.norm(), skull_->outer_radius_mm(q) - skull_->thickness_mm(q), 0.3);
    EXPECT_GE(r.thickness_mm[j], 4.0 - 0.5);
    EXPECT_LE(r.thickness_mm[j], 14.0 + 0.5);
  }
}

TEST_F(PhantomPlan, DepthChangePerTurnIsAtMostP) {
  const PlanRequest req = vault_request();
  const PlanResult r = plan(*mesh_, req);
  // Compare each point with the point one turn later (same wrapped φ).
  const auto& path = r.main_path;
  size_t k2 = 0;
  for (size_t k = 0; k < path.size(); k += 7) {
    const double target = path[k].phi_rad + 2 * M_PI;
    while (k2 < path.size() && path[k2].phi_rad < target) ++k2;
    if (k2 >= path.size()) break;
    const double dz = (path[k].position_mm - path[k2].position_mm).dot(r.n);
    EXPECT_LE(dz, req.depth_per_turn_mm + 0.02) << "at φ " << path[k].phi_rad;
    EXPECT_GE(dz, -0.02);
  }
}

TEST_F(PhantomPlan, AuxCoincidesWithTheInnerContour) {
  const PlanResult r = plan(*mesh_, vault_request());
  for (const auto& w : r.aux_path) {
    EXPECT_DOUBLE_EQ(w.alpha, 1.0);
    // Nearest inner-contour sample.
    double best = 1e9;
    for (const auto& s : r.inner) best = std::min(best, (s.point_mm - w.position_mm).norm());
    EXPECT_LT(best, 0.2);
  }
}

TEST_F(PhantomPlan, ToolAxisMakesThetaWithTheTangentAndQuaternionsAreContinuous) {
  const PlanRequest req = vault_request();
  const PlanResult r = plan(*mesh_, req);
  for (const auto* path : {&r.main_path, &r.aux_path}) {
    for (size_t k = 1; k + 1 < path->size(); ++k) {
      const auto& w = (*path)[k];
      const Eigen::Vector3d y = w.orientation * Eigen::Vector3d::UnitY();
      const Eigen::Vector3d t =
          ((*path)[k + 1].position_mm - (*path)[k - 1].position_mm).normalized();
      EXPECT_NEAR(std::acos(std::clamp(y.dot(t), -1.0, 1.0)), req.tilt_rad, 2.0 * M_PI / 180)
          << "waypoint " << k;
      EXPECT_LT(y.dot(r.n), 0) << "the tool must point into the bone";
      const auto& prev = (*path)[k - 1].orientation;
      EXPECT_GT(prev.dot(w.orientation), 0) << "sign flip at " << k;
      EXPECT_LT(prev.angularDistance(w.orientation), 5.0 * M_PI / 180) << "jump at " << k;
    }
  }
  EXPECT_GT(r.main_path.back().orientation.dot(r.aux_path.front().orientation), 0);
}

TEST_F(PhantomPlan, SmoothingKeepsFramesUnitAndBoundsTheStep) {
  PlanRequest req = vault_request();
  req.smoothing_sigma_mm = 2.0;
  const PlanResult r = plan(*mesh_, req);
  for (size_t k = 1; k < r.main_path.size(); ++k) {
    EXPECT_NEAR(r.main_path[k].orientation.norm(), 1.0, 1e-9);
    EXPECT_LT(r.main_path[k - 1].orientation.angularDistance(r.main_path[k].orientation),
              3.0 * M_PI / 180);
  }
}

TEST_F(PhantomPlan, WaypointsAreEvenlySpacedAndProgressIsMonotone) {
  PlanRequest req = vault_request();
  req.ball_clearance = false;  // the resampling's spacing (the clearance raises points after it)
  const PlanResult r = plan(*mesh_, req);
  for (size_t k = 1; k < r.main_path.size(); ++k) {
    EXPECT_LE((r.main_path[k].position_mm - r.main_path[k - 1].position_mm).norm(),
              req.waypoint_spacing_mm + 1e-6);
    EXPECT_GT(r.main_path[k].progress, r.main_path[k - 1].progress);
  }
  EXPECT_DOUBLE_EQ(r.main_path.front().progress, 0.0);
  EXPECT_DOUBLE_EQ(r.main_path.back().progress, 1.0);
}

TEST_F(PhantomPlan, RigidMotionOfModelAndInputsMovesThePlanTheSameWay) {
  const PlanRequest req = vault_request();
  PlanRequest with_axis = req;
  with_axis.axis = outer_normal_near(*mesh_, req.center_mm, 6.0);
  with_axis.x_init = Eigen::Vector3d::UnitX();
  with_axis.reference = Eigen::Vector3d(1, 0.2, 0).normalized();
  const PlanResult a = plan(*mesh_, with_axis);

  const Eigen::Isometry3d T = Eigen::Translation3d(15, -40, 7) *
                              Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
  TriangleMesh moved = *mesh_;
  for (auto& p : moved.vertices_mm) p = T * p;
  PlanRequest req_moved = with_axis;
  req_moved.center_mm = T * req.center_mm;
  req_moved.axis = T.linear() * *with_axis.axis;
  req_moved.x_init = T.linear() * *with_axis.x_init;
  req_moved.reference = T.linear() * *with_axis.reference;
  const PlanResult b = plan(moved, req_moved);

  ASSERT_EQ(a.n_turns, b.n_turns);
  ASSERT_EQ(a.main_path.size(), b.main_path.size());
  for (size_t k = 0; k < a.main_path.size(); k += 5) {
    EXPECT_LT((T * a.main_path[k].position_mm - b.main_path[k].position_mm).norm(), 1e-6);
    const Eigen::Quaterniond qa(T.linear() * a.main_path[k].orientation.toRotationMatrix());
    EXPECT_LT(qa.angularDistance(b.main_path[k].orientation), 1e-6);
  }
}

TEST(PlannerErrors, OuterOnlyMeshGetsNoInnerSurfaceWithTheRange) {
  phantom::PhantomParams p;
  const phantom::PhantomSkull skull(p);
  TriangleMesh full = skull.mesh();
  full.triangles.resize(full.triangles.size() / 2);  // keep only the outer surface
  PlanRequest r;
  r.center_mm = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
  try {
    plan(full, r);
    FAIL() << "planned on an outer-only mesh";
  } catch (const PlanError& e) {
    EXPECT_EQ(e.code(), "no_inner_surface") << e.what();
    ASSERT_TRUE(e.details().contains("phi_ranges"));
    EXPECT_EQ(e.details()["phi_ranges"][0]["from_deg"], 0.0);
  }
}

TEST(PlannerErrors, CylinderLeavingTheSkullNamesTheRange) {
  const TriangleMesh m = plate(10, 6, 10);  // 20 mm plate; R = 12 leaves it at the corners
  PlanRequest r = plate_request();
  r.radius_mm = 12;
  try {
    plan(m, r);
    FAIL();
  } catch (const PlanError& e) {
    EXPECT_EQ(e.code(), "cylinder_outside_skull") << e.what();
    EXPECT_FALSE(e.details()["phi_ranges"].empty());
  }
}

TEST(PlannerErrors, BadParametersNameTheirField) {
  const TriangleMesh m = plate(40, 6, 10);
  auto field_of = [&](auto mutate) {
    PlanRequest r = plate_request();
    mutate(r);
    try {
      plan(m, r);
    } catch (const PlanError& e) {
      return e.details().value("field", std::string("?")) + "/" + e.code();
    }
    return std::string("accepted");
  };
  EXPECT_EQ(field_of([](PlanRequest& r) { r.depth_per_turn_mm = 0; }),
            "depth_per_turn_mm/invalid_parameter");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.depth_per_turn_mm = -1; }),
            "depth_per_turn_mm/invalid_parameter");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.radius_mm = 1.5; }), "radius_mm/invalid_parameter");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.axis = Eigen::Vector3d::Zero(); }),
            "axis/degenerate_axis");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.tilt_rad = 0; }), "tilt_deg/invalid_parameter");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.waypoint_spacing_mm = 0; }),
            "waypoint_spacing_mm/invalid_parameter");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.max_thickness_mm = 3; }), "?/implausible_thickness");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.merge_gap_mm = 21; }),
            "merge_gap_mm/invalid_parameter");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.merge_gap_mm = -1; }),
            "merge_gap_mm/invalid_parameter");
  EXPECT_EQ(field_of([](PlanRequest& r) { r.max_surface_slope_deg = 90; }),
            "max_surface_slope_deg/invalid_parameter");
}

// ---- The inner surface's rule (wall_profile.h) and its continuity (inner_surface.h) --------

WallProfile runs(std::vector<BoneRun> r) {
  return {LineStatus::kOk, std::move(r)};
}

TEST(InnerSurface, GapsBelowTheMergeGapAreInsideTheBoneTheFirstWiderOneEndsIt) {
  PlanRequest req;  // merge_gap_mm 4
  const auto c = inner_candidates(runs({{0, -2}, {-3.5, -4}, {-9, -11}}), req);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].cost(), 1);  // stops above a 1.5 mm gap: leaves bone
  EXPECT_EQ(c[1].cost(), 0);  // the rule's own choice: the 5 mm gap below ends the bone
  EXPECT_DOUBLE_EQ(c[1].z_mm, -4);
  EXPECT_EQ(c[2].cost(), 2);  // crosses the 5 mm gap
  req.max_thickness_mm = 10;  // 11 mm is implausible: no candidate
  EXPECT_EQ(inner_candidates(runs({{0, -2}, {-3.5, -4}, {-9, -11}}), req).size(), 2u);
}

// 360 lines: `arc` lines where the rule stops at a wide pocket (z = -2; crossing it reaches
// z = -7), the others solid to z = -7 except for a narrow gap just above -7 that the rule
// merges (stopping above it, at -2, is the alternative).
std::vector<std::vector<InnerCandidate>> pocket_lines(int arc) {
  std::vector<std::vector<InnerCandidate>> lines(360);
  for (int j = 0; j < 360; ++j)
    lines[j] = j < arc ? std::vector<InnerCandidate>{{0, -2, 0, false}, {1, -7, 1, false}}
                       : std::vector<InnerCandidate>{{0, -2, 0, true}, {1, -7, 0, false}};
  return lines;
}

StepBound test_bound() {
  PlanRequest req;
  req.radius_mm = 12;
  return step_bound(req);
}

TEST(InnerSurface, ContinuityFollowsTheDominantSurfaceAndCrossingCountsDouble) {
  auto deep_on = [](const std::vector<std::vector<InnerCandidate>>& lines,
                    const std::vector<int>& pick) {
    int deep = 0;
    for (size_t j = 0; j < lines.size(); ++j) deep += lines[j][pick[j]].z_mm == -7;
    return deep;
  };
  // 100 pocket lines: crossing them (cost 200) beats stopping on the 260 others (260).
  auto lines = pocket_lines(100);
  EXPECT_EQ(deep_on(lines, choose_inner(lines, test_bound())), 360);
  // 130 pocket lines: crossing costs 260, stopping on the other 230 costs 230.
  lines = pocket_lines(130);
  EXPECT_EQ(deep_on(lines, choose_inner(lines, test_bound())), 0);
}

TEST(InnerSurface, AContourContinuousOnlyAcrossAWideGapEverywhereIsRefused) {
  std::vector<std::vector<InnerCandidate>> lines(360);
  for (int j = 0; j < 360; ++j)  // the rule's choice zigzags by 3 mm; crossing is smooth
    lines[j] = {{0, -2.0 - 3 * (j % 2), 0, false}, {1, -9, 1, false}};
  try {
    choose_inner(lines, test_bound());
    FAIL() << "crossed a wide gap on every line";
  } catch (const PlanError& e) {
    EXPECT_EQ(e.code(), "contour_discontinuous");
    EXPECT_EQ(e.details()["contour"], "inner");
  }
}

TEST(InnerSurface, StepBoundIsASlopeOverTheArcPlusAFacetFloor) {
  PlanRequest req;
  req.radius_mm = 6;
  req.samples_per_turn = 360;
  req.max_surface_slope_deg = 45;
  const StepBound b = step_bound(req);
  EXPECT_NEAR(b.at(1), 0.25 + 2 * M_PI * 6 / 360, 1e-12);
  EXPECT_NEAR(b.at(4), 0.25 + 4 * 2 * M_PI * 6 / 360, 1e-12);
}

TEST(PlannerErrors, SmallHolesAreInterpolatedLargeOnesAreErrors) {
  TriangleMesh m = plate(40, 6, 80);
  // Remove top-face triangles around φ = 0 at R = 10 (a hole ~1 mm wide).
  auto holed = [&](double half_width_mm) {
    TriangleMesh h = m;
    std::erase_if(h.triangles, [&](const std::array<uint32_t, 3>& t) {
      const Eigen::Vector3d c =
          (h.vertices_mm[t[0]] + h.vertices_mm[t[1]] + h.vertices_mm[t[2]]) / 3;
      return c.z() > 0 && std::abs(c.y()) < half_width_mm && c.x() > 8 && c.x() < 12;
    });
    return h;
  };
  PlanRequest tolerant = plate_request();
  tolerant.max_hole_deg = 15;  // the hole spans about ±6° at R = 10 mm
  const PlanResult r = plan(holed(0.6), tolerant);
  int interpolated = 0;
  for (const auto& s : r.outer) {
    interpolated += s.interpolated;
    EXPECT_NEAR(s.z_mm, 3.0, 1e-9);  // filled from both sides of the hole
  }
  EXPECT_GT(interpolated, 0);
  try {
    plan(holed(0.6), plate_request());  // the default 5° does not cover it
    FAIL() << "a 12° hole was silently filled";
  } catch (const PlanError& e) {
    EXPECT_EQ(e.code(), "cylinder_outside_skull") << e.what();
    const auto& range = e.details()["phi_ranges"];
    ASSERT_FALSE(range.empty());
  }
}

TEST(PlanJson, RequestRoundTripsAndRejectsUnknownFields) {
  const auto j = nlohmann::json::parse(R"({"center_mm":[1,2,3],"axis":[0,0,1],"radius_mm":9,
      "depth_per_turn_mm":0.4,"tilt_deg":60})");
  const PlanRequest r = request_from_json(j);
  EXPECT_DOUBLE_EQ(r.radius_mm, 9);
  EXPECT_NEAR(r.tilt_rad, M_PI / 3, 1e-12);
  EXPECT_NEAR(request_to_json(r)["tilt_deg"].get<double>(), 60, 1e-9);
  EXPECT_THROW(request_from_json(
                   nlohmann::json::parse(R"({"center_mm":[0,0,0],"axis":[0,0,1],"radius":9})")),
               PlanError);
  EXPECT_THROW(request_from_json(nlohmann::json::parse(R"({"center_mm":[0,0],"axis":[0,0,1]})")),
               PlanError);
  EXPECT_THROW(request_from_json(nlohmann::json::parse(R"({"center_mm":[0,0,0]})")), PlanError);
  const auto k = request_from_json(nlohmann::json::parse(
      R"({"center_mm":[0,0,0],"axis":[0,0,1],"merge_gap_mm":2.5,"max_surface_slope_deg":70})"));
  EXPECT_DOUBLE_EQ(k.merge_gap_mm, 2.5);
  EXPECT_DOUBLE_EQ(k.max_surface_slope_deg, 70);
  EXPECT_DOUBLE_EQ(request_to_json(k)["max_surface_slope_deg"].get<double>(), 70);
  EXPECT_DOUBLE_EQ(PlanRequest{}.merge_gap_mm, 4.0);
}

TEST(PlanJson, ResultCarriesGapsAndWarnings) {
  PlanResult r;
  r.gaps.push_back({"crossed", 20, 110, 91, 7.5, 8.4, 3.0, 3.1});
  r.warnings.push_back({"air_cavity_crossed", "text", {{"phi_ranges", nlohmann::json::array()}}});
  const auto j = result_to_json(r, PlanRequest{});
  ASSERT_EQ(j["gaps"].size(), 1u);
  EXPECT_EQ(j["gaps"][0]["kind"], "crossed");
  EXPECT_EQ(j["gaps"][0]["width_mm"], nlohmann::json({7.5, 8.4}));
  EXPECT_EQ(j["gaps"][0]["depth_mm"], nlohmann::json({3.0, 3.1}));
  EXPECT_EQ(j["gaps"][0]["lines"], 91);
  EXPECT_EQ(j["warnings"][0]["code"], "air_cavity_crossed");
}

TEST(Phantom, ThicknessStaysInRangeAndLayersSum) {
  phantom::PhantomParams p;
  p.seed = 3;
  const phantom::PhantomSkull s(p);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d d(std::sin(i * 0.37) * std::cos(i * 1.3),
                            std::sin(i * 0.37) * std::sin(i * 1.3), std::cos(i * 0.37));
    const auto l = s.layers(d);
    EXPECT_GE(l.total_mm, 4.0);
    EXPECT_LE(l.total_mm, 14.0);
    EXPECT_NEAR(l.outer_table_mm + l.diploe_mm + l.inner_table_mm, l.total_mm, 1e-9);
    EXPECT_GT(l.diploe_mm, 0.5);
  }
  const auto stats = geometry::compute_stats(s.mesh());
  EXPECT_EQ(stats.open_edges, 0u);
  EXPECT_EQ(stats.non_manifold_edges, 0u);
  EXPECT_EQ(stats.components, 2u);  // outer and inner surfaces
}

TEST(Phantom, SameSeedSameSkullOtherSeedOtherSkull) {
  phantom::PhantomParams a, b, c;
  a.seed = b.seed = 11;
  c.seed = 12;
  const Eigen::Vector3d d = Eigen::Vector3d(0.3, -0.2, 0.9).normalized();
  EXPECT_EQ(phantom::PhantomSkull(a).thickness_mm(d), phantom::PhantomSkull(b).thickness_mm(d));
  EXPECT_NE(phantom::PhantomSkull(a).thickness_mm(d), phantom::PhantomSkull(c).thickness_mm(d));
}

}  // namespace
}  // namespace cranio::planning

namespace cranio::planning {
namespace {

// T_aux continues in T_main's last tool frame: no orientation step at the seam for the robot
// to turn in one cycle (framed and smoothed apart, the ends differed by ~5°).
TEST(PlannerSeam, TheAuxiliaryTurnStartsInTheMainPathsLastToolFrame) {
  for (double radius_mm : {3.0, 6.0, 10.0}) {
    const phantom::PhantomSkull skull{phantom::PhantomParams{}};
    PlanRequest r;
    r.center_mm = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
    r.radius_mm = radius_mm;
    r.depth_per_turn_mm = 1.0;
    const PlanResult plan = planning::plan(skull.mesh(), r);
    const double seam_deg =
        plan.main_path.back().orientation.angularDistance(plan.aux_path.front().orientation) * 180 /
        M_PI;
    double step_deg = 0;  // the largest step between neighbours along T_aux itself
    for (size_t i = 1; i < plan.aux_path.size(); ++i)
      step_deg = std::max(
          step_deg, plan.aux_path[i - 1].orientation.angularDistance(plan.aux_path[i].orientation) *
                        180 / M_PI);
    EXPECT_LE(seam_deg, std::max(0.5, 1.5 * step_deg)) << "R " << radius_mm;
  }
}

}  // namespace
}  // namespace cranio::planning
