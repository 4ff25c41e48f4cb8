// Algorithm 1 against sequences worked by hand (the numbers in the comments), then its
// behaviour: a lone spike does not lock, a sustained breakthrough does, and the lock holds.
#include "perception/abf.h"

#include <gtest/gtest.h>

namespace cranio::perception {
namespace {

AbfParams hand_params() {
  AbfParams p;  // the defaults, spelled out so the hand calculation below stays true
  p.alpha_st = 0.5;
  p.alpha_tr = 0.9;
  p.tau = 0.5;
  p.lambda_pen = 0.2;
  p.lambda_bst = 1.5;
  p.w = {0.5, 0.5};
  p.epsilon = 0;
  return p;
}

void expect_belief(const Belief& b, const Belief& expected) {
  for (size_t i = 0; i < kNumStates; ++i) EXPECT_NEAR(b[i], expected[i], 1e-4) << "state " << i;
}

TEST(Abf, SmoothsAndPredictsFromAir) {
  AdaptiveBayesianFilter f(hand_params());
  // Ō0 = b0 = e1. α = α_st: L = .5·[.1 .9 0 0 0] + .5·[1 0 0 0 0] = [.55 .45 0 0 0].
  // prior = row 0 of A = [.9 .1 0 0 0]; post = [.495 .045] → b = [.9167 .0833].
  EXPECT_EQ(f.step({0.1, 0.9, 0, 0, 0}), kAir);
  expect_belief(f.belief(), {0.91667, 0.08333, 0, 0, 0});
  expect_belief(f.smoothed(), {0.55, 0.45, 0, 0, 0});
}

TEST(Abf, ContextGatingMovesDeepEvidenceUpWhileAboveTheInnerCortex) {
  AbfParams p = hand_params();
  p.b0 = {0, 0, 1, 0, 0};  // in the diploë
  AdaptiveBayesianFilter f(p);
  // L = .5·[0 0 .2 .8 0] + .5·[0 0 1 0 0] = [0 0 .6 .4 0]; δ = .4·(1 − .2) = .32;
  // L[Cort1] += .16, L[Canc] += .16 → .76; L[Cort2] = .08, L[Break] = 0.
  // prior = [0 0 .95 .05 0]: post = [0 0 .722 .004 0] → b = [0 0 .99449 .00551 0].
  EXPECT_EQ(f.step({0, 0, 0.2, 0.8, 0}), kCanc);
  expect_belief(f.belief(), {0, 0, 0.99449, 0.00551, 0});
  // Ō keeps the observation before gating.
  expect_belief(f.smoothed(), {0, 0, 0.6, 0.4, 0});
}

TEST(Abf, BoostAndFastSmoothingFromTheInnerCortexThenLock) {
  AbfParams p = hand_params();
  p.b0 = {0, 0, 0, 1, 0};
  AdaptiveBayesianFilter f(p);
  // O[Break] = .7 > τ from Cort2: α = α_tr = .9. L = .9·O + .1·e4 = [0 0 0 .37 .63];
  // boost: L[Break] = .945. prior = [0 0 0 .9 .1]: post = [.333 .0945] → [.77895 .22105].
  EXPECT_EQ(f.step({0, 0, 0, 0.3, 0.7}), kCort2);
  expect_belief(f.belief(), {0, 0, 0, 0.77895, 0.22105});
  EXPECT_FALSE(f.locked());
  // L = .9·O + .1·[.37 .63] = [.307 .693], boost → 1.0395; prior = [.70105 .29895]:
  // post = [.21522 .31076]: breakthrough wins, b locks to e5.
  EXPECT_EQ(f.step({0, 0, 0, 0.3, 0.7}), kBreak);
  EXPECT_TRUE(f.locked());
  expect_belief(f.belief(), {0, 0, 0, 0, 1});
  const Belief smoothed = f.smoothed();
  // Locked: any observation returns breakthrough, e5 and the last Ō.
  EXPECT_EQ(f.step({1, 0, 0, 0, 0}), kBreak);
  expect_belief(f.belief(), {0, 0, 0, 0, 1});
  expect_belief(f.smoothed(), smoothed);
  f.reset();
  EXPECT_FALSE(f.locked());
  expect_belief(f.belief(), p.b0);
}

TEST(Abf, ALoneSpikeDoesNotLockButASustainedBreakthroughDoes) {
  AbfParams p;
  p.b0 = {0, 0, 0, 1, 0};
  AdaptiveBayesianFilter f(p);
  const Belief cortical = {0, 0, 0.05, 0.9, 0.05}, spike = {0, 0, 0, 0.4, 0.6},
               breakthrough = {0, 0, 0, 0.1, 0.9};
  for (int i = 0; i < 20; ++i) f.step(cortical);
  f.step(spike);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(f.step(cortical), kCort2) << "cycle " << i;
  int cycles = 0;
  while (f.step(breakthrough) != kBreak) ASSERT_LT(++cycles, 10);
  EXPECT_LE(cycles, 3) << "sustained breakthrough evidence should lock within a few cycles";
}

TEST(Abf, ARearmedFilterNeedsFreshEvidenceThroughTheInnerTableToLockAgain) {
  AbfParams p;
  p.b0 = {0, 0, 0, 1, 0};
  AdaptiveBayesianFilter f(p);
  const Belief breakthrough = {0, 0, 0, 0.1, 0.9};
  while (f.step(breakthrough) != kBreak) {
  }
  ASSERT_TRUE(f.locked());
  f.rearm();
  EXPECT_FALSE(f.locked());
  expect_belief(f.belief(), {0, 0, 1, 0, 0});
  expect_belief(f.smoothed(), {0, 0, 1, 0, 0});
  // From the diploë A has no way to breakthrough in one cycle, whatever the evidence.
  EXPECT_NE(f.step(breakthrough), kBreak);
  int cycles = 1;
  while (f.step(breakthrough) != kBreak) ASSERT_LT(++cycles, 200);
  EXPECT_TRUE(f.locked());  // … and the breakthrough is found again
}

TEST(Abf, NeverGoesBackALayer) {
  AdaptiveBayesianFilter f;
  for (int i = 0; i < 50; ++i) f.step({0, 0.05, 0.9, 0.05, 0});
  ASSERT_EQ(argmax(f.belief()), kCanc);
  for (int i = 0; i < 50; ++i) EXPECT_NE(f.step({0.9, 0.1, 0, 0, 0}), kAir);
  EXPECT_LT(f.belief()[kAir], 1e-100);  // A never returns mass to air; what is left is ε dust
}

TEST(Abf, SettingsAreCheckedWithTheKeyNamed) {
  auto message = [](const char* text) {
    try {
      AbfParams::from_json(nlohmann::json::parse(text));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(R"({"tau": 2})").find("abf.tau"), std::string::npos);
  EXPECT_NE(message(R"({"gain": 1})").find("abf.gain"), std::string::npos);
  EXPECT_NE(message(R"({"A": [[1,0,0,0,0],[0.5,0.5,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]})")
                .find("back a layer"),
            std::string::npos);
  EXPECT_NE(message(R"({"A": [[0.5,0,0,0,0],[0,1,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]})")
                .find("sums to"),
            std::string::npos);
  // From the diploë straight to breakthrough: a re-armed filter could lock on its next cycle.
  EXPECT_NE(message(R"({"A": [[1,0,0,0,0],[0,1,0,0,0],[0,0,0.9,0,0.1],[0,0,0,1,0],[0,0,0,0,1]]})")
                .find("skips a layer"),
            std::string::npos);
  const AbfParams p = AbfParams::from_json(nlohmann::json::parse(R"({"lambda_bst": 3})"));
  EXPECT_EQ(p.lambda_bst, 3);
  EXPECT_EQ(AbfParams::from_json(p.to_json()).to_json(), p.to_json());
}

}  // namespace
}  // namespace cranio::perception
