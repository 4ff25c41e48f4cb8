// The planner on CT bone (issue #20): the inner contour is the boundary of the cranial cavity,
// not the first pore between the tables. Synthetic CTs go through the real CT import; plans
// are checked against the analytic surfaces or by an independent line caster.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "geometry/model_import.h"
#include "line_caster.h"
#include "plan_checker.h"
#include "planning/planner.h"
#include "synthetic_skull.h"

namespace cranio::planning {
namespace {

using testing::CheckOptions;
using testing::LineCaster;
using testing::SkullCtSpec;

geometry::TriangleMesh import_ct(const SkullCtSpec& spec) {
  geometry::ImportOptions o;
  o.iso_hu = 300;
  return geometry::import_model(testing::skull_ct_mha(spec), "synthetic-skull.mha", "", o).mesh;
}

PlanRequest window_request(const SkullCtSpec& spec, double radius_mm) {
  PlanRequest r;  // as in the issue: cranio-plan … --depth-per-turn 0.5 --tilt 10
  const Eigen::Vector2d c = spec.window_xy_mm;
  r.center_mm = {c.x(), c.y(), spec.outer_z_mm(c.x(), c.y())};
  r.axis = Eigen::Vector3d::UnitZ();
  r.radius_mm = radius_mm;
  r.depth_per_turn_mm = 0.5;
  r.tilt_rad = 10 * M_PI / 180;
  // Which surface the planner takes, to 0.05 mm: the tip on it, without the ball's clearance
  // (which raises it by ≈ 0.03 mm here; its own tests are ball_clearance_test.cc).
  r.ball_clearance = false;
  return r;
}

// Largest distance along z of T_aux from the true inner surface, and of T_main outside the
// bone (0 when every point is between the surfaces).
struct Misfit {
  double aux_mm = 0, main_mm = 0;
};

Misfit misfit(const PlanResult& plan, const SkullCtSpec& spec) {
  Misfit m;
  for (const auto& w : plan.aux_path) {
    const Eigen::Vector3d& p = w.position_mm;
    m.aux_mm = std::max(m.aux_mm, std::abs(p.z() - spec.inner_z_mm(p.x(), p.y())));
  }
  for (const auto& w : plan.main_path) {
    const Eigen::Vector3d& p = w.position_mm;
    const double above = p.z() - spec.outer_z_mm(p.x(), p.y());
    const double below = spec.inner_z_mm(p.x(), p.y()) - p.z();
    m.main_mm = std::max({m.main_mm, above, below});
  }
  return m;
}

TEST(PlannerCt, DiploicCavityOverPartOfTheWindowLeavesAuxOnTheInnerSurface) {
  const SkullCtSpec spec;  // a 1.5 mm pocket 2.4 mm under the outer surface, φ 20°–110°
  const geometry::TriangleMesh mesh = import_ct(spec);
  // The hazard is in the imported surface: a wall line over the pocket sees two bone runs.
  const LineCaster caster(mesh);
  const double x = 12 * std::cos(65 * M_PI / 180), y = 12 * std::sin(65 * M_PI / 180);
  const auto bone = caster.bone({x, y, 100}, {0, 0, -1}, 60).runs;
  ASSERT_EQ(bone.size(), 2u);
  const double top_r = spec.outer_radius_mm - spec.pocket_top_depth_mm;
  EXPECT_NEAR(bone[1].enter_t_mm - bone[0].exit_t_mm,
              spec.sphere_z_mm(top_r, x, y) - spec.sphere_z_mm(top_r - spec.pocket_width_mm, x, y),
              0.01);
  for (double radius : {6.0, 12.0}) {
    const PlanResult plan = planning::plan(mesh, window_request(spec, radius));
    const Misfit m = misfit(plan, spec);
    EXPECT_LT(m.aux_mm, 0.05) << "R " << radius << ": T_aux is off the inner surface";
    EXPECT_LT(m.main_mm, 0.05) << "R " << radius << ": T_main leaves the bone";
  }
}

const PlanWarning* warning(const PlanResult& plan, const std::string& code) {
  for (const auto& w : plan.warnings)
    if (w.code == code) return &w;
  return nullptr;
}

const GapReport* gap(const PlanResult& plan, const std::string& kind) {
  for (const auto& g : plan.gaps)
    if (g.kind == kind) return &g;
  return nullptr;
}

TEST(PlannerCt, MergedGapsAreReportedWithTheirRangeAndWidth) {
  const SkullCtSpec spec;
  const PlanResult plan = planning::plan(import_ct(spec), window_request(spec, 12));
  const GapReport* merged = gap(plan, "merged");
  ASSERT_NE(merged, nullptr);
  EXPECT_NEAR(merged->from_deg, spec.pocket_psi_min_deg, 2.0);
  EXPECT_NEAR(merged->to_deg, spec.pocket_psi_max_deg, 2.0);
  // Along a wall line the pocket is wider than radially (the sphere is tilted to n̂); it
  // narrows at its rounded side walls.
  const double top_r = spec.outer_radius_mm - spec.pocket_top_depth_mm;
  double widest = 0;
  for (int k = 0; k < 360; ++k) {
    const double x = 12 * std::cos(k * M_PI / 180), y = 12 * std::sin(k * M_PI / 180);
    if (spec.in_pocket_column(x, y))
      widest = std::max(widest, spec.sphere_z_mm(top_r, x, y) -
                                    spec.sphere_z_mm(top_r - spec.pocket_width_mm, x, y));
  }
  EXPECT_GT(merged->width_min_mm, 0);
  EXPECT_NEAR(merged->width_max_mm, widest, 0.02);
  EXPECT_NEAR(merged->depth_min_mm, spec.pocket_top_depth_mm, 0.3);
  EXPECT_TRUE(plan.warnings.empty()) << plan.warnings.front().message;
}

// With the old 0.3 mm merge gap the pocket is "wide"; continuity with the neighbouring wall
// lines, which run through solid bone to the inner surface, still finds the cavity boundary.
TEST(PlannerCt, ContinuityCrossesAPocketTheMergeGapWouldStopAt) {
  const SkullCtSpec spec;
  const geometry::TriangleMesh mesh = import_ct(spec);
  for (double radius : {6.0, 12.0}) {
    PlanRequest r = window_request(spec, radius);
    r.merge_gap_mm = 0.3;
    const PlanResult plan = planning::plan(mesh, r);
    EXPECT_LT(misfit(plan, spec).aux_mm, 0.05) << "R " << radius;
    const PlanWarning* w = warning(plan, "air_cavity_crossed");
    ASSERT_NE(w, nullptr) << "R " << radius;
    EXPECT_NEAR(w->details["phi_ranges"][0]["from_deg"].get<double>(), spec.pocket_psi_min_deg, 2);
    EXPECT_NEAR(w->details["phi_ranges"][0]["to_deg"].get<double>(), spec.pocket_psi_max_deg, 2);
  }
}

// A frontal sinus: 3 mm anterior table, 8 mm of air, 2 mm posterior table (CT means, see
// docs/planner.md). Over part of the window it is crossed and warned about; over all of it
// nothing shows that it is not the cranial cavity, so the plan stops at it and warns that bone
// lies beyond.
SkullCtSpec sinus_spec(bool whole_window) {
  SkullCtSpec s;
  s.inner_radius_mm = 67;
  s.pocket_top_depth_mm = 3;
  s.pocket_width_mm = 8;
  s.z_min_mm = 44;
  if (whole_window) {
    s.pocket_rho_min_mm = -1;
    s.pocket_rho_max_mm = 30;
    s.pocket_psi_min_deg = 0;
    s.pocket_psi_max_deg = 360;
  }
  return s;
}

TEST(PlannerCt, FrontalSinusOverPartOfTheWindowIsCrossedWithAWarning) {
  const SkullCtSpec spec = sinus_spec(false);
  const geometry::TriangleMesh mesh = import_ct(spec);
  for (double radius : {6.0, 12.0}) {
    const PlanResult plan = planning::plan(mesh, window_request(spec, radius));
    EXPECT_LT(misfit(plan, spec).aux_mm, 0.05) << "R " << radius;
    const PlanWarning* w = warning(plan, "air_cavity_crossed");
    ASSERT_NE(w, nullptr);
    EXPECT_GT(w->details["width_max_mm"].get<double>(), spec.pocket_width_mm);
    EXPECT_NEAR(w->details["phi_ranges"][0]["from_deg"].get<double>(), spec.pocket_psi_min_deg, 2);
    EXPECT_NEAR(w->details["phi_ranges"][0]["to_deg"].get<double>(), spec.pocket_psi_max_deg, 2);
    EXPECT_EQ(warning(plan, "bone_beyond_inner_surface"), nullptr);
  }
}

TEST(PlannerCt, FrontalSinusUnderTheWholeWindowStopsAtItAndWarnsOfBoneBeyond) {
  const SkullCtSpec spec = sinus_spec(true);
  const geometry::TriangleMesh mesh = import_ct(spec);
  const double sinus_r = spec.outer_radius_mm - spec.pocket_top_depth_mm;
  for (double radius : {6.0, 12.0}) {
    const PlanResult plan = planning::plan(mesh, window_request(spec, radius));
    for (const auto& w : plan.aux_path) {
      const Eigen::Vector3d& p = w.position_mm;
      EXPECT_NEAR(p.z(), spec.sphere_z_mm(sinus_r, p.x(), p.y()), 0.05) << "R " << radius;
    }
    const PlanWarning* w = warning(plan, "bone_beyond_inner_surface");
    ASSERT_NE(w, nullptr) << "R " << radius;
    ASSERT_EQ(w->details["phi_ranges"].size(), 1u);
    EXPECT_EQ(w->details["phi_ranges"][0]["from_deg"].get<double>(), 0.0);
    EXPECT_EQ(w->details["phi_ranges"][0]["to_deg"].get<double>(), 359.0);
    EXPECT_GT(w->details["width_min_mm"].get<double>(), spec.pocket_width_mm - 0.1);
  }
}

// A plate whose underside steps from z = -3 (y < 0) to z = 0 (y > 0): the inner contour has a
// real 3 mm cliff where the wall circle crosses y = 0, which must not be interpolated across.
geometry::TriangleMesh stepped_plate() {
  geometry::TriangleMesh m;
  auto quad = [&](Eigen::Vector3d a, Eigen::Vector3d b, Eigen::Vector3d c, Eigen::Vector3d d) {
    const auto base = static_cast<uint32_t>(m.vertices_mm.size());
    m.vertices_mm.insert(m.vertices_mm.end(), {a, b, c, d});
    m.triangles.push_back({base, base + 1, base + 2});
    m.triangles.push_back({base, base + 2, base + 3});
  };
  quad({-30, -30, 3}, {30, -30, 3}, {30, 30, 3}, {-30, 30, 3});    // top, facing +z
  quad({-30, -30, -3}, {-30, 0, -3}, {30, 0, -3}, {30, -30, -3});  // y < 0 underside, -z
  quad({-30, 0, 0}, {-30, 30, 0}, {30, 30, 0}, {30, 0, 0});        // y > 0 underside, -z
  quad({-30, 0, -3}, {-30, 0, 0}, {30, 0, 0}, {30, 0, -3});        // the cliff, +y
  return m;
}

TEST(PlannerCt, AContourJumpIsRefusedWithItsRangeNotInterpolated) {
  PlanRequest r;
  r.center_mm = {0.3, 0.2, 0};  // off the cliff's plane, so no wall line runs along it
  r.axis = Eigen::Vector3d::UnitZ();
  r.radius_mm = 10;
  try {
    planning::plan(stepped_plate(), r);
    FAIL() << "planned across a 3 mm cliff";
  } catch (const PlanError& e) {
    ASSERT_EQ(e.code(), "contour_discontinuous") << e.what();
    EXPECT_EQ(e.details()["contour"], "inner");
    const auto& ranges = e.details()["phi_ranges"];
    ASSERT_GE(ranges.size(), 2u) << ranges.dump();
    bool near0 = false, near180 = false;
    for (const auto& range : ranges) {
      const double from = range["from_deg"].get<double>(), to = range["to_deg"].get<double>();
      near0 |= from <= 2 || to >= 358;
      near180 |= from <= 182 && to >= 176;
    }
    EXPECT_TRUE(near0 && near180) << ranges.dump();
    EXPECT_NEAR(e.details()["step_mm"].get<double>(), 3.0, 0.01);
  }
}

// ---- Random sites over real bone, each plan or refusal checked by the line caster ----------

struct Site {
  Eigen::Vector3d centre_mm, axis;
};

struct Tally {
  int planned = 0, refused = 0, with_merged_gaps = 0;
  std::map<std::string, int> refusals;
  std::vector<std::string> failures;
};

void plan_and_check(const geometry::TriangleMesh& mesh, const LineCaster& caster,
                    const std::vector<Site>& sites, double max_hole_deg, Tally* tally) {
  const CheckOptions opt;
  for (size_t s = 0; s < sites.size(); ++s)
    for (double radius : {6.0, 12.0}) {
      PlanRequest r;
      r.center_mm = sites[s].centre_mm;
      r.axis = sites[s].axis;
      r.radius_mm = radius;
      r.depth_per_turn_mm = 0.5;
      r.tilt_rad = 10 * M_PI / 180;
      r.max_hole_deg = max_hole_deg;
      const std::string where = "site " + std::to_string(s) + " R " + std::to_string(radius);
      try {
        const PlanResult plan = planning::plan(mesh, r);
        ++tally->planned;
        tally->with_merged_gaps += gap(plan, "merged") != nullptr;
        const auto v = testing::check_plan(caster, plan, r, opt);
        if (!v.ok) tally->failures.push_back(where + ": " + v.why);
      } catch (const PlanError& e) {
        ++tally->refused;
        ++tally->refusals[e.code()];
        const auto v = testing::check_refusal(caster, e, r, opt);
        if (!v.ok) tally->failures.push_back(where + ": wrong refusal: " + v.why);
      }
    }
}

std::string summary(const Tally& t) {
  std::ostringstream s;
  s << t.planned << " planned (" << t.with_merged_gaps << " with merged gaps), " << t.refused
    << " refused:";
  for (const auto& [code, n] : t.refusals) s << " " << code << " " << n;
  for (const auto& f : t.failures) s << "\n  " << f;
  return s.str();
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << "missing test data " << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// headsq's vault: the volume's top slices (z = 0 mm is cut through the cranium, z grows
// caudally), so window centres on the lateral wall at z in [R + 2, 24] mm; around the head's
// vertical axis at any azimuth. The axis is the caster's own plane fit to the outer surface.
std::vector<Site> headsq_sites(const LineCaster& caster, const geometry::TriangleMesh& mesh,
                               uint32_t seed, int count) {
  const auto box = geometry::bounding_box(mesh);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<Site> sites;
  while (static_cast<int>(sites.size()) < count) {
    const double azimuth = 2 * M_PI * unit(rng), z = 14 + 10 * unit(rng);
    const Eigen::Vector3d dir(std::cos(azimuth), std::sin(azimuth), 0);
    const Eigen::Vector3d axis_point(0.5 * (box.min_mm.x() + box.max_mm.x()),
                                     0.5 * (box.min_mm.y() + box.max_mm.y()), z);
    const auto hit = caster.first_hit(axis_point + 150 * dir, -dir, 150);
    if (!hit) continue;
    sites.push_back({*hit, testing::surface_normal(caster, *hit, dir, 4)});
  }
  return sites;
}

TEST(PlannerCt, RandomVaultSitesOnTheRealHeadCtAreRightOrRightlyRefused) {
  geometry::ImportOptions o;
  // headsq is not in HU: air reads ≈ 100 and brain ≈ 1075, so 300 HU (cortical bone, the
  // import's default) is ≈ 1325. At VTK's customary 1150 (≈ 120 HU) brain voxels reach the
  // threshold and leave islands in the cavity.
  o.iso_hu = 1325;
  const auto model =
      geometry::import_model(read_file(CRANIO_SHARED_DATA "/ct/headsq.mha"), "headsq.mha", "", o);
  const LineCaster caster(model.mesh);
  Tally tally;
  // 3.2 mm voxels leave pinholes in thin bone: holes up to 10° are interpolated (if no jump).
  plan_and_check(model.mesh, caster, headsq_sites(caster, model.mesh, 20261, 30), 10, &tally);
  EXPECT_TRUE(tally.failures.empty()) << summary(tally);
  // At 3.2 mm voxels thin bone has holes and the skull base folds: most refusals are right
  // (each was confirmed above), but at least a quarter of the windows must be planned.
  EXPECT_GE(tally.planned, 15) << summary(tally);
  std::cout << "[headsq] " << summary(tally) << "\n";
}

// The vault of the shared outer skull (cm, y up) grown into a two-table skull with 1–2 mm
// diploic pockets; sites at elevations of 35°–90° from the cap's centre.
TEST(PlannerCt, RandomVaultSitesOnTheCavitySkullAreRightOrRightlyRefused) {
  geometry::ImportOptions o;
  o.unit = "cm";
  const auto outer = geometry::import_model(read_file(CRANIO_SHARED_DATA "/meshes/skull-outer.obj"),
                                            "skull-outer.obj", "", o);
  const geometry::TriangleMesh mesh = testing::cavity_skull(outer.mesh, {});
  const LineCaster caster(mesh);
  std::mt19937 rng(4242);
  std::uniform_real_distribution<double> unit(0, 1);
  const Eigen::Vector3d centre(0, 75, 2);
  std::vector<Site> sites;
  while (sites.size() < 30) {
    const double azimuth = 2 * M_PI * unit(rng), elevation = (35 + 55 * unit(rng)) * M_PI / 180;
    const Eigen::Vector3d dir(std::cos(elevation) * std::cos(azimuth), std::sin(elevation),
                              std::cos(elevation) * std::sin(azimuth));
    const auto hit = caster.first_hit(centre + 200 * dir, -dir, 200);
    if (hit) sites.push_back({*hit, testing::surface_normal(caster, *hit, dir, 4)});
  }
  Tally tally;
  plan_and_check(mesh, caster, sites, 5, &tally);
  EXPECT_TRUE(tally.failures.empty()) << summary(tally);
  EXPECT_GE(tally.planned, 50) << summary(tally);
  EXPECT_GE(tally.with_merged_gaps, 10) << "the pockets must meet the windows: " << summary(tally);
  std::cout << "[cavity skull] " << summary(tally) << "\n";
}

}  // namespace
}  // namespace cranio::planning
