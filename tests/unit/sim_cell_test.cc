// The simulated cell end to end: robot servo, compliant tool, true skull, sensors.
#include "simulation/sim_cell.h"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <sstream>

#include "planning/planner.h"
#include "robot/cell_layout.h"
#include "robot/inverse_kinematics.h"

namespace cranio::simulation {
namespace {

robot::KinematicChain iiwa() {
  std::ifstream in(CRANIO_SHARED_DATA "/robot/iiwa14.urdf");
  std::ostringstream s;
  s << in.rdbuf();
  return robot::KinematicChain::from_urdf(s.str(), "link_0", "link_ee");
}

// Tool 150 mm along the flange's z; TCP Y (the tool axis) = flange z.
Eigen::Isometry3d tool() {
  return robot::spindle_tool(150);
}

// A tool pointing straight down (Y = −z base) with its tip at p.
Eigen::Isometry3d down_at(const Eigen::Vector3d& p) {
  return Eigen::Translation3d(p) * Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX());
}

struct Cell {
  explicit Cell(const Eigen::Isometry3d& T_model_true = Eigen::Isometry3d::Identity(),
                uint64_t seed = 3, const std::function<void(SimCellParams&)>& tweak = {}) {
    auto chain = iiwa();
    chain.set_tool(tool());
    SimCellParams p;
    p.seed = seed;
    p.T_base_model = Eigen::Isometry3d(Eigen::Translation3d(550, 0, 150));
    p.T_model_true = T_model_true;
    p.T_flange_tcp = tool();
    p.window_center_model_mm =
        phantom::PhantomSkull(p.skull).outer_point_mm(Eigen::Vector3d::UnitZ());
    p.window_axis_model = Eigen::Vector3d::UnitZ();
    p.window_half_width_mm = 6;
    vertex_base = p.T_base_model * p.window_center_model_mm;
    if (tweak) tweak(p);
    const auto ik = robot::solve_ik(chain, down_at(vertex_base + Eigen::Vector3d(0, 0, 5)),
                                    robot::ready_pose());
    EXPECT_TRUE(ik.converged) << ik.position_error_mm;
    cell = std::make_unique<SimCell>(chain, p, ik.q);
    audio.reserve(512);
    fb.audio = &audio;
  }
  std::unique_ptr<SimCell> cell;
  Eigen::Vector3d vertex_base;
  std::vector<float> audio;
  CellFeedback fb;
};

TEST(SimCell, HoldingInAirCutsNothingAndReadsNoForce) {
  Cell c;
  double fsum = 0;
  for (int k = 0; k < 50; ++k) {
    c.cell->cycle(std::nullopt, true, &c.fb);
    for (int s = 0; s < c.fb.wrench_count; ++s)
      fsum += std::abs(c.fb.wrench[static_cast<size_t>(s)][1]);
    EXPECT_EQ(c.fb.truth_label, 0);
    EXPECT_EQ(c.audio.size(), 441u);
  }
  EXPECT_LT(fsum / 500, 0.5);
  EXPECT_EQ(c.cell->bone().total_removed_mm3(), 0.0);
}

// Descends straight down at 1 mm/s from 5 mm above the vertex until `stop_mm` below it.
double descend(Cell& c, double stop_mm, double* breakthrough_depth_mm) {
  double commanded = 5.0;
  int last_label = 0;
  *breakthrough_depth_mm = -1;
  for (int k = 0; k < 3000 && commanded > -stop_mm; ++k) {
    commanded -= 0.01;  // 1 mm/s at 100 Hz
    c.cell->cycle(down_at(c.vertex_base + Eigen::Vector3d(0, 0, commanded)), true, &c.fb);
    EXPECT_GE(static_cast<int>(c.fb.truth_label), last_label == 4 ? 4 : 0);
    if (c.fb.truth_label == 4 && last_label != 4) *breakthrough_depth_mm = -commanded;
    last_label = c.fb.truth_label;
  }
  return commanded;
}

TEST(SimCell, CuttingDownThroughTheVaultExposesDuraAtTheTrueThickness) {
  Cell c;
  double at = 0;
  descend(c, 12.0, &at);
  ASSERT_TRUE(c.cell->dura_exposed());
  const double thickness =
      phantom::PhantomSkull(phantom::PhantomParams{}).thickness_mm(Eigen::Vector3d::UnitZ());
  // The command leads the tip by the servo lag and the deflection: breakthrough comes a
  // little after the commanded depth passes the thickness.
  EXPECT_GT(at, thickness - 0.2);
  EXPECT_LT(at, thickness + 1.5);
  EXPECT_GT(c.cell->max_penetration_mm(), 0.0);
}

TEST(SimCell, TipThroughIsLocalWhereTheLabelIsGlobal) {
  // Through the vault at the vertex, then sideways at the same depth onto bone not yet cut:
  // the label stays 4 (the dura was exposed once), tip_through says where the tip is.
  Cell c;
  double at = 0;
  const double z = descend(c, 12.0, &at);
  ASSERT_TRUE(c.cell->dura_exposed());
  EXPECT_TRUE(c.fb.tip_through) << "the tip is through where it broke through";
  // Back up 3 mm, move 6 mm sideways in air above the bone, and go down until it cuts.
  const Eigen::Vector3d side(6, 0, 0);
  for (int k = 1; k <= 100; ++k)
    c.cell->cycle(down_at(c.vertex_base + Eigen::Vector3d(0, 0, z + 20 * k / 100.0)), true, &c.fb);
  for (int k = 1; k <= 200; ++k)
    c.cell->cycle(down_at(c.vertex_base + side * (k / 200.0) + Eigen::Vector3d(0, 0, z + 20)), true,
                  &c.fb);
  // Down beside the first hole: in bone 1.5 mm above the depth it broke through at, the tip
  // is not through there; 1.5 mm below it is.
  bool through_early = false;
  for (double depth = z + 20; depth > -(at - 1.5); depth -= 0.01) {
    c.cell->cycle(down_at(c.vertex_base + side + Eigen::Vector3d(0, 0, depth)), true, &c.fb);
    EXPECT_EQ(c.fb.truth_label, 4);
    through_early |= c.fb.tip_through;
  }
  EXPECT_FALSE(through_early) << "through beside the hole before the bone's depth";
  for (double depth = -(at - 1.5); depth > -(at + 1.5); depth -= 0.01)
    c.cell->cycle(down_at(c.vertex_base + side + Eigen::Vector3d(0, 0, depth)), true, &c.fb);
  EXPECT_TRUE(c.fb.tip_through);
}

TEST(SimCell, ARegistrationErrorMovesTheTrueBreakthrough) {
  Cell exact;
  Cell shifted(Eigen::Isometry3d(Eigen::Translation3d(0, 0, -1.5)));  // the true skull 1.5 mm lower
  double a = 0, b = 0;
  descend(exact, 12.0, &a);
  descend(shifted, 12.0, &b);
  EXPECT_NEAR(b - a, 1.5, 0.3);
}

TEST(SimCell, TheResidualIsUnderTheGrooveWhereverTheRegistrationErrorPutIt) {
  // Reproduces the closed-loop failures of 2026-12-16 (local oracle: 10/24 free, 12 with a
  // "shell left"): the residual was read on the planned circle, which a registration error
  // of 1–2 mm moves onto the groove's wall, so a groove cut through all round read as bone
  // left. Here the true skull is 1.5 mm sideways of the registered one; the helix follows the
  // registered circle down, never deeper than 0.1 mm past the true inner surface under the
  // tip (as the closed loop cuts: just through), and goes round once more at the bottom.
  Cell c(Eigen::Isometry3d(Eigen::Translation3d(1.5, 0, 0)));
  const double r = 4.0, feed_mm_s = 8.0, pitch_mm = 1.0;
  const auto& g = c.cell->bone().spec();
  auto target = [&](double phi, double depth) {
    Eigen::Vector3d p = c.vertex_base + Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), 0);
    const Column* col = c.cell->bone().column(p);
    const double floor_z = col && col->bone ? g.origin_mm.z() + col->z_inner - 0.1 : -1e9;
    p.z() = std::max(c.vertex_base.z() - depth, floor_z);
    return down_at(p);
  };
  double depth = -1.0, phi = 0;
  for (int k = 0; k < 200; ++k) c.cell->cycle(target(0, depth), true, &c.fb);
  while (depth < 9.0 + 2.0) {
    phi += feed_mm_s * 0.01 / r;
    depth += pitch_mm * feed_mm_s * 0.01 / (2 * M_PI * r);
    c.cell->cycle(target(phi, depth), true, &c.fb);
  }
  for (int k = 0; k < 400; ++k) {
    phi += feed_mm_s * 0.01 / r;
    c.cell->cycle(target(phi, depth), true, &c.fb);
  }
  EXPECT_LT(c.cell->max_penetration_mm(), 0.3);
  const auto truth = c.cell->contour_truth(r);
  EXPECT_TRUE(truth.flap_free) << "under the groove: worst " << truth.max_mm << " mm";
  EXPECT_LE(truth.max_mm, 0.05);
  EXPECT_GT(truth.planned_circle_max_mm, 0.5) << "the planned circle lies on the groove's wall";
  // An uncut skull has its whole thickness under every direction.
  Cell uncut(Eigen::Isometry3d(Eigen::Translation3d(1.5, 0, 0)));
  EXPECT_GT(uncut.cell->contour_truth(r).max_mm, 3.0);
  EXPECT_FALSE(uncut.cell->contour_truth(r).flap_free);
}

TEST(SimCell, AHelixDownTheContourFreesTheFlap) {
  Cell c;
  const double r = 4.0, pitch_mm = 1.0, feed_mm_s = 8.0;
  const double turn_mm = 2 * M_PI * r;
  double depth = -1.0, phi = 0;  // start 1 mm above the vertex
  auto residual_max = [&] {
    double worst = 0;
    for (double v : c.cell->residual_along_circle(r, 72)) worst = std::max(worst, v);
    return worst;
  };
  EXPECT_GT(residual_max(), 4.0);
  // Reach the start, then descend along the helix to 1 mm past the thickest bone (9 mm).
  for (int k = 0; k < 200; ++k)
    c.cell->cycle(down_at(c.vertex_base + Eigen::Vector3d(r, 0, -depth)), true, &c.fb);
  while (depth < 9.0 + 2.0) {
    phi += feed_mm_s * 0.01 / r;
    depth += pitch_mm * feed_mm_s * 0.01 / turn_mm;
    const Eigen::Vector3d p(r * std::cos(phi), r * std::sin(phi), -depth);
    c.cell->cycle(down_at(c.vertex_base + p), true, &c.fb);
  }
  for (int k = 0; k < 100; ++k) {  // one last turn at the bottom
    phi += feed_mm_s * 0.01 / r;
    c.cell->cycle(
        down_at(c.vertex_base + Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), -depth)),
        true, &c.fb);
  }
  EXPECT_TRUE(c.cell->dura_exposed());
  EXPECT_LE(residual_max(), 0.5) << "the groove should be through all the way round";
}

TEST(SimCell, ThickerTrueBoneAndASkullShiftMoveBreakthroughByTheirSize) {
  Cell exact;
  Cell thicker(Eigen::Isometry3d::Identity(), 3,
               [](SimCellParams& p) { p.skull.thickness_bias_mm = 1.0; });
  // The skull drops 1 mm along −z at t = 5 s, before the tool reaches bone.
  Cell shifted(Eigen::Isometry3d::Identity(), 3, [](SimCellParams& p) {
    p.skull_shift_mm = Eigen::Vector3d(0, 0, -1.0);
    p.skull_shift_at_s = 5.0;
  });
  double a = 0, b = 0, c = 0;
  descend(exact, 13.0, &a);
  descend(thicker, 13.0, &b);
  descend(shifted, 13.0, &c);
  EXPECT_NEAR(b - a, 1.0, 0.3);
  EXPECT_NEAR(c - a, 1.0, 0.3);
}

TEST(SimCell, OvershootIsMeasuredUntilTheToolStopsDescending) {
  Cell c;
  double commanded = 5.0, at = -1;
  // Descend until breakthrough, then 0.3 mm more, then hold.
  for (int k = 0; k < 3000; ++k) {
    if (at < 0 || commanded > -(at + 0.3)) commanded -= 0.01;
    c.cell->cycle(down_at(c.vertex_base + Eigen::Vector3d(0, 0, commanded)), true, &c.fb);
    if (c.fb.truth_label == 4 && at < 0) at = -commanded;
    if (at > 0 && k > 0 && commanded <= -(at + 0.3) &&
        c.cell->time_s() > 1.0 + c.cell->breakthrough_time_s())
      break;
  }
  ASSERT_GT(at, 0);
  EXPECT_GT(c.cell->overshoot_mm(), 0.05);
  EXPECT_LT(c.cell->overshoot_mm(), 1.5);
  EXPECT_LE(c.cell->overshoot_mm(), c.cell->max_penetration_mm() + 1e-12);
}

TEST(SimCell, DenseStrutsInTheDiploeMakeSoundBurstsOnSomeSkulls) {
  int with_bursts = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    Cell c(Eigen::Isometry3d::Identity(), seed);
    double at = 0;
    descend(c, 8.0, &at);
    if (c.cell->bursts() > 0) ++with_bursts;
  }
  EXPECT_GT(with_bursts, 0) << "no skull of six had a strut the tool cut";
  EXPECT_LT(with_bursts, 6) << "struts are random: some skulls have none";
}

TEST(SimCell, SameSeedSameSignals) {
  Cell a(Eigen::Isometry3d::Identity(), 9), b(Eigen::Isometry3d::Identity(), 9);
  for (int k = 0; k < 300; ++k) {
    const auto target = down_at(a.vertex_base + Eigen::Vector3d(0, 0, 5.0 - 0.01 * k));
    a.cell->cycle(target, true, &a.fb);
    b.cell->cycle(target, true, &b.fb);
    ASSERT_EQ(a.fb.wrench, b.fb.wrench);
    ASSERT_EQ(a.audio, b.audio);
  }
}

}  // namespace
}  // namespace cranio::simulation
