// The simulated rib experiment: sanity, layer order, truth and determinism.
#include "simulation/plate_trial.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "test_dir.h"

namespace cranio::simulation {
namespace {

double mean_abs_axial(const recording::Recording& r, uint8_t label, size_t from = 0) {
  double sum = 0;
  size_t n = 0;
  for (size_t i = from; i < r.wrench.size(); ++i)
    if (r.labels[i] == label) {
      sum += std::abs(r.wrench[i][1]);
      ++n;
    }
  return n ? sum / n : 0;
}

double rms(const std::vector<float>& a, size_t from, size_t to) {
  double s = 0;
  for (size_t i = from; i < to; ++i) s += a[i] * a[i];
  return std::sqrt(s / std::max<size_t>(1, to - from));
}

class PlateTrial : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    PlateTrialParams p;
    p.seed = 21;
    p.feed_mm_s = 1.0;
    p.spindle_rpm = 40000;
    rec_ = simulate_plate_trial(p, &truth_);
  }
  static inline recording::Recording rec_;
  static inline PlateTruth truth_;
};

TEST_F(PlateTrial, LabelsGoAirOuterCancellousInnerBreakthroughInOrder) {
  uint8_t last = 0;
  std::array<int, 5> seen{};
  for (uint8_t l : rec_.labels) {
    if (l != 0 || last == 0) {
      EXPECT_GE(l, last) << "labels must not go back";
    }
    if (l != 0) last = l;
    ++seen[l];
  }
  for (int l = 0; l < 5; ++l)
    EXPECT_GT(seen[static_cast<size_t>(l)], 0) << "label " << l << " never seen";
}

TEST_F(PlateTrial, NoForceInAirAndMoreInCorticalThanCancellousAtEqualFeed) {
  // The first samples are in air, before contact.
  double air = 0;
  for (size_t i = 0; i < 200; ++i) {
    ASSERT_EQ(rec_.labels[i], 0);
    air += std::abs(rec_.wrench[i][1]);
  }
  EXPECT_LT(air / 200, 0.5);
  const double cortical = mean_abs_axial(rec_, 3), cancellous = mean_abs_axial(rec_, 2);
  // In a plunge the ball's rim still cuts the layer above, so whole-label means mix layers.
  EXPECT_GT(cortical, cancellous) << "inner cortical " << cortical << " N, cancellous "
                                  << cancellous << " N";
  EXPECT_GT(cortical, 2.0);
  EXPECT_LT(cortical, 20.0) << "drilling studies report mean forces of 4–19 N";
}

// With tables thicker than the ball's radius, the end of each layer is cut by the whole ball.
TEST(PlateTrialLayers, FullyEngagedCorticalNeedsMoreForceThanCancellous) {
  PlateTrialParams p;
  p.seed = 2;
  p.outer_table_mm = 3.0;
  p.diploe_mm = 3.5;
  p.inner_table_mm = 2.5;
  p.feed_mm_s = 1.0;
  p.diploe_density_g_cm3 = 0.6;
  const auto r = simulate_plate_trial(p);
  auto tail_mean = [&](uint8_t label) {
    std::vector<double> f;
    for (size_t i = 0; i < r.wrench.size(); ++i)
      if (r.labels[i] == label) f.push_back(std::abs(r.wrench[i][1]));
    double s = 0;
    const size_t from = f.size() * 7 / 10;
    for (size_t i = from; i < f.size(); ++i) s += f[i];
    return s / static_cast<double>(f.size() - from);
  };
  EXPECT_GT(tail_mean(1), 1.5 * tail_mean(2)) << tail_mean(1) << " vs " << tail_mean(2);
  EXPECT_GT(tail_mean(3), 1.5 * tail_mean(2)) << tail_mean(3) << " vs " << tail_mean(2);
}

TEST(CuttingForce, CorticalTakesMoreForceThanCancellousAtEqualFeedAndFasterFeedMore) {
  const CutterParams c;
  const double cortical = cutting_force_n(c, 0.01, 0.001, 1.0, 1.85, 1.5);
  const double cancellous = cutting_force_n(c, 0.01, 0.001, 1.0, 0.6, 1.5);
  EXPECT_NEAR(cortical / cancellous, 1.85 / 0.6, 1e-9);
  EXPECT_EQ(cutting_force_n(c, 0.0, 0.001, 1.0, 1.85, 1.5), 0.0);
  // Double the feed removes twice the volume per second: force rises, but less than twice
  // (thicker chips cut more efficiently — the size effect).
  const double fast = cutting_force_n(c, 0.02, 0.001, 2.0, 1.85, 1.5);
  EXPECT_GT(fast, cortical);
  EXPECT_LT(fast, 2 * cortical);
  // Higher spindle speed lowers force (thinner chips but much faster edges).
  CutterParams quick = c;
  quick.spindle_rpm = 80000;
  EXPECT_LT(cutting_force_n(quick, 0.01, 0.001, 1.0, 1.85, 1.5), cortical);
}

TEST_F(PlateTrial, BreakthroughTruthIsTheFirstBreakthroughLabelAndForceDropsAfter) {
  ASSERT_GT(truth_.breakthrough_time_s, 0);
  size_t first = 0;
  while (first < rec_.labels.size() && rec_.labels[first] != 4) ++first;
  EXPECT_NEAR(first / 1000.0, truth_.breakthrough_time_s, 1e-9);
  ASSERT_EQ(rec_.events.size(), 1u);
  EXPECT_EQ(rec_.events[0].type, "breakthrough");
  EXPECT_GT(truth_.overshoot_mm, 0.0);
  EXPECT_LT(truth_.overshoot_mm, 1.0);
  // Once the commanded depth is reached the tool only creeps while its deflection relaxes
  // (the compliance lets go): the force decays towards noise.
  const double cutting = mean_abs_axial(rec_, 3);
  const double end = mean_abs_axial(rec_, 4, rec_.wrench.size() - 100);
  EXPECT_LT(end, 0.4 * cutting) << end << " N at the end vs " << cutting << " N cutting";
  EXPECT_LT(mean_abs_axial(rec_, 4, rec_.wrench.size() - 100),
            mean_abs_axial(rec_, 4, rec_.wrench.size() - 300) + 1e-9);
}

TEST_F(PlateTrial, SoundIsLouderWhileCuttingThanAtIdleAfterwards) {
  const double rate = rec_.metadata["audio_rate_hz"];
  size_t cut_from = 0;
  while (rec_.labels[cut_from] != 3) ++cut_from;
  const size_t a = static_cast<size_t>(cut_from / 1000.0 * rate);
  const double cutting = rms(rec_.audio, a, a + 2000);
  const double idle = rms(rec_.audio, rec_.audio.size() - 4000, rec_.audio.size());
  EXPECT_GT(cutting, 1.3 * idle);
  EXPECT_NEAR(static_cast<double>(rec_.audio.size()) / rate, rec_.wrench.size() / 1000.0, 0.02);
}

TEST(PlateTrialDeterminism, SameSeedSameBytesOtherSeedOtherPlate) {
  testing::TempDir dir;
  PlateTrialParams p;
  p.seed = 5;
  recording::write(dir.path() / "a.crec", simulate_plate_trial(p));
  recording::write(dir.path() / "b.crec", simulate_plate_trial(p));
  auto bytes = [&](const char* n) {
    std::ifstream in(dir.path() / n, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  };
  EXPECT_EQ(bytes("a.crec"), bytes("b.crec"));
  p.seed = 6;
  recording::write(dir.path() / "c.crec", simulate_plate_trial(p));
  EXPECT_NE(bytes("a.crec"), bytes("c.crec"));
}

TEST(PlateTrialBackground, MixesTheRealMachineRoomRecording) {
  PlateTrialParams p;
  p.seed = 8;
  p.background_wav = CRANIO_SHARED_DATA "/sounds/circular_saw.wav";
  const auto with = simulate_plate_trial(p);
  p.background_wav.clear();
  const auto without = simulate_plate_trial(p);
  ASSERT_EQ(with.audio.size(), without.audio.size());
  EXPECT_NE(with.audio, without.audio);
  EXPECT_EQ(with.wrench, without.wrench) << "background sound must not change the force";
}

}  // namespace
}  // namespace cranio::simulation
