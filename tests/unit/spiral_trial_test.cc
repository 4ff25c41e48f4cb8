// An open-loop spiral craniotomy on the phantom: planned, followed, recorded, judged.
#include "simulation/spiral_trial.h"

#include <gtest/gtest.h>

#include <algorithm>

namespace cranio::simulation {
namespace {

// The plan alone on an exact skull (no registration error, the truth's thickness): with the
// paper's tip on the inner contour the leaning ball goes through; with the ball's clearance
// (the default) it stops on the inner surface. The flap comes free either way.
class SpiralTrialPlan : public ::testing::TestWithParam<bool> {};

TEST_P(SpiralTrialPlan, OpenLoopMillsToTheInnerSurfaceAndFreesTheFlapOnAnExactSkull) {
  const bool clearance = GetParam();
  SpiralTrialParams p;
  p.seed = 2;
  p.radius_mm = 3;  // a small window keeps the test short
  p.depth_per_turn_mm = 1.0;
  p.v_set_mm_s = 4.0;
  p.v_safe_mm_s = 2.0;
  p.ball_clearance = clearance;
  p.urdf = CRANIO_SHARED_DATA "/robot/iiwa14.urdf";
  SpiralTruth truth;
  const auto rec = simulate_spiral_trial(p, &truth);
  EXPECT_EQ(rec.metadata["trial"], "spiral");
  EXPECT_EQ(rec.wrench.size(), rec.labels.size());
  EXPECT_EQ(rec.wrench.size(), rec.cycles.size() * 10);
  // Every layer was cut in order; the dura is reached only by the tip-on-contour plan.
  std::array<int, 5> seen{};
  for (uint8_t l : rec.labels) ++seen[l];
  for (int l = 1; l < 4; ++l) EXPECT_GT(seen[static_cast<size_t>(l)], 0) << "label " << l;
  EXPECT_EQ(seen[4] > 0, !clearance);
  EXPECT_EQ(truth.dura_exposed, !clearance);
  EXPECT_EQ(std::count_if(rec.events.begin(), rec.events.end(),
                          [](const auto& e) { return e.type == "breakthrough"; }),
            clearance ? 0 : 1);
  // T_main ends on the inner contour and T_aux goes round it once more: with no registration
  // error the flap comes free without a deep plunge into the dura.
  EXPECT_TRUE(truth.flap_free) << "residual max " << truth.residual_max_mm << " mm";
  EXPECT_LT(truth.max_penetration_mm, clearance ? 0.05 : 2.5);
  if (clearance) {
    EXPECT_LT(truth.residual_max_mm, 0.3);
  }
  EXPECT_GT(truth.duration_s, 10.0);
}

std::string plan_name(const ::testing::TestParamInfo<bool>& p) {
  return p.param ? "BallClear" : "TipOnContour";
}
INSTANTIATE_TEST_SUITE_P(TipOrBall, SpiralTrialPlan, ::testing::Values(false, true), plan_name);

}  // namespace
}  // namespace cranio::simulation

namespace cranio::simulation {
namespace {

// Oracle perception: the truth label, 3 cycles (30 ms) late, latched at breakthrough.
PerceptionFn oracle() {
  auto history = std::make_shared<std::vector<int>>();
  return [history](const CycleSensing& s) {
    history->push_back(s.truth_label);
    const size_t n = history->size();
    return n > 3 ? (*history)[n - 4] : 0;
  };
}

SpiralTruth craniotomy(execution::Strategy strategy, double bias_mm) {
  SpiralTrialParams p;
  p.seed = 5;
  p.radius_mm = 3;
  p.depth_per_turn_mm = 1.0;
  p.v_set_mm_s = 4.0;
  p.v_safe_mm_s = 1.0;
  p.urdf = CRANIO_SHARED_DATA "/robot/iiwa14.urdf";
  p.strategy = strategy;
  p.perception = oracle();
  p.truth_thickness_bias_mm = bias_mm;
  SpiralTruth t;
  simulate_spiral_trial(p, &t);
  return t;
}

// The paper's comparison in miniature, with perception taken out of the question: the CT
// says the bone is 1.2 mm thicker than it is. Open loop follows the plan into the dura;
// stopping at breakthrough leaves bone; Algorithm 2 frees the flap without injury.
TEST(SpiralTrial, ProjectionIsSafeWhereOpenLoopInjuresAndStopLeavesBone) {
  const SpiralTruth open = craniotomy(execution::Strategy::kOpenLoop, -1.2);
  EXPECT_TRUE(open.dural_injury) << "max penetration " << open.max_penetration_mm << " mm";
  const SpiralTruth stop = craniotomy(execution::Strategy::kStop, -1.2);
  EXPECT_GE(stop.detected_time_s, stop.breakthrough_time_s);
  EXPECT_FALSE(stop.dural_injury);
  EXPECT_FALSE(stop.flap_free) << "residual max " << stop.residual_max_mm << " mm";
  const SpiralTruth proj = craniotomy(execution::Strategy::kProjection, -1.2);
  EXPECT_GE(proj.detected_time_s, proj.breakthrough_time_s);
  EXPECT_FALSE(proj.dural_injury) << "max penetration " << proj.max_penetration_mm << " mm";
  EXPECT_TRUE(proj.flap_free) << "residual max " << proj.residual_max_mm << " mm";
  // δ moves T_aux up (out of the skull) by about the thickness error.
  EXPECT_GT(proj.delta_mm.norm(), 0.3);
}

}  // namespace
}  // namespace cranio::simulation
