// The skulls trials are milled on (trial_skull.h), and what the simulator takes as their bone.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "robot/cell_layout.h"
#include "robot/inverse_kinematics.h"
#include "simulation/sim_cell.h"
#include "simulation/trial_skull.h"

namespace cranio::simulation {
namespace {

const TrialSkull& skull_880() {  // the first skull of the 2026-12-24 campaign
  static const auto s =
      TrialSkull::make("anatomical", 880, CRANIO_SHARED_DATA "/meshes/skull-outer.obj");
  return *s;
}

// The steepest rise of the inner surface across a window's contour (radial lines through the
// planned circle, ±3 mm, every 2°), over 0.5 mm: what a 2 mm ball meets beside its lowest point.
template <typename InnerAt>
double steepest_inner_rise_mm(const WindowChoice& w, double radius_mm, InnerAt inner_at) {
  const Eigen::Vector3d c = w.axis.normalized(), a = c.unitOrthogonal(), b = c.cross(a);
  double worst = 0;
  for (int deg = 0; deg < 360; deg += 2) {
    const double phi = deg * M_PI / 180;
    const Eigen::Vector3d dir = std::cos(phi) * a + std::sin(phi) * b;
    double last = NAN;
    for (double x = radius_mm - 3; x <= radius_mm + 3 + 1e-9; x += 0.5) {
      const double z = inner_at(w.centre_mm + x * dir, c);
      if (std::isfinite(last) && std::isfinite(z)) worst = std::max(worst, std::abs(z - last));
      last = z;
    }
  }
  return worst;
}

TEST(TrialSkull, AnAnatomicalPhantomsScanHasStepsInItsInnerSurfaceThatItsAnatomyHasNot) {
  // The window of the campaign's trial 880000 (R 8 mm here), where completion by the ring went
  // 0.53 mm into the dura when the simulator milled the scan: beside the ball's lowest point
  // (0.28 mm of bone left, ringing) the scan's inner surface rose 1.1 mm in 0.86 mm. The 300 HU
  // surface of 0.8 mm voxels terraces; the anatomy it was made from does not.
  const TrialSkull& s = skull_880();
  const WindowChoice w = s.draw_window(8, 880000);
  const double scan_mm =
      steepest_inner_rise_mm(w, 8, [&](const Eigen::Vector3d& p, const Eigen::Vector3d& c) {
        const Column col = s.ct()->column(p, c, s.ct_params());
        return col.bone ? double(col.z_inner) : NAN;
      });
  const double anatomy_mm =
      steepest_inner_rise_mm(w, 8, [&](const Eigen::Vector3d& p, const Eigen::Vector3d& c) {
        const phantom::LayerDepths l = s.anatomical()->along_line(p, c, 20.0);
        return l.bone ? l.inner_mm : NAN;
      });
  EXPECT_GT(scan_mm, 0.55);
  EXPECT_LT(anatomy_mm, 0.4);
}

TEST(TrialSkull, AnAnatomicalTrialMillsTheAnatomyAndTakesOnlyTheDensityFromTheScan) {
  const TrialSkull& s = skull_880();
  const WindowChoice w = s.draw_window(6, 880001);
  std::ifstream in(CRANIO_SHARED_DATA "/robot/iiwa14.urdf");
  std::ostringstream urdf;
  urdf << in.rdbuf();
  auto chain = robot::KinematicChain::from_urdf(urdf.str(), "link_0", "link_ee");
  SimCellParams p;
  p.ct = s.ct();
  p.ct_params = s.ct_params();
  p.anatomical = s.anatomical();
  p.T_flange_tcp = robot::spindle_tool(150);
  chain.set_tool(p.T_flange_tcp);
  p.window_center_model_mm = w.centre_mm;
  p.window_axis_model = w.axis;
  p.window_half_width_mm = 3;
  p.T_base_model = robot::window_up_pose(w.centre_mm, w.axis, Eigen::Vector3d(550, 0, 220));
  const auto ik = robot::solve_ik(chain,
                                  Eigen::Isometry3d(Eigen::Translation3d(550, 0, 240)) *
                                      Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()),
                                  robot::ready_pose());
  ASSERT_TRUE(ik.converged);
  const SimCell cell(chain, p, ik.q);
  const Eigen::Vector3d c = w.axis.normalized(), a = c.unitOrthogonal(), b = c.cross(a);
  for (const Eigen::Vector2d& d :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(1.5, -2), Eigen::Vector2d(-2, 1)}) {
    const Eigen::Vector3d q_model = w.centre_mm + d.x() * a + d.y() * b;
    const Column* col = cell.bone().column(p.T_base_model * q_model);
    ASSERT_NE(col, nullptr);
    ASSERT_TRUE(col->bone);
    // The grid's lines run along the window axis through the grid plane at the window centre.
    const phantom::LayerDepths l = s.anatomical()->along_line(q_model, c, 20.0);
    const double plane = 0;  // q_model lies in that plane: depths along c from it
    EXPECT_NEAR(col->z_inner, plane + l.inner_mm, 0.06) << d.transpose();
    EXPECT_NEAR(col->z_outer, plane + l.outer_mm, 0.06) << d.transpose();
  }
}

}  // namespace
}  // namespace cranio::simulation
