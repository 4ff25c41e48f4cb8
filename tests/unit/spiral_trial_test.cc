// An open-loop spiral craniotomy on the phantom: planned, followed, recorded, judged.
#include "simulation/spiral_trial.h"

#include <gtest/gtest.h>

namespace cranio::simulation {
namespace {

TEST(SpiralTrial, OpenLoopMillsThroughAndFreesTheFlapOnAnExactSkull) {
  SpiralTrialParams p;
  p.seed = 2;
  p.radius_mm = 3;  // a small window keeps the test short
  p.depth_per_turn_mm = 1.0;
  p.v_set_mm_s = 4.0;
  p.v_safe_mm_s = 2.0;
  p.urdf = CRANIO_SHARED_DATA "/robot/iiwa14.urdf";
  SpiralTruth truth;
  const auto rec = simulate_spiral_trial(p, &truth);
  EXPECT_EQ(rec.metadata["trial"], "spiral");
  EXPECT_EQ(rec.wrench.size(), rec.labels.size());
  EXPECT_EQ(rec.wrench.size(), rec.cycles.size() * 10);
  // Every layer was cut in order, and breakthrough was reached.
  std::array<int, 5> seen{};
  for (uint8_t l : rec.labels) ++seen[l];
  for (int l = 1; l < 5; ++l) EXPECT_GT(seen[static_cast<size_t>(l)], 0) << "label " << l;
  EXPECT_TRUE(truth.dura_exposed);
  ASSERT_EQ(rec.events.size(), 1u);
  // T_main ends on the inner contour and T_aux goes round it once more: with no registration
  // error the flap comes free without a deep plunge into the dura.
  EXPECT_TRUE(truth.flap_free) << "residual max " << truth.residual_max_mm << " mm";
  EXPECT_LT(truth.max_penetration_mm, 2.5);
  EXPECT_GT(truth.duration_s, 10.0);
}

}  // namespace
}  // namespace cranio::simulation
