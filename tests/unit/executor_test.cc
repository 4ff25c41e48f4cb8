// Algorithm 2 step by step with ideal tracking and scripted perception: the v_set → v_safe
// switch at ξ_safe, the latch, δ of eq. (6) (sign and size), T_mod, residual removal at
// v_safe once round the loop, and the retract; then the stop and open-loop baselines.
#include "execution/executor.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cranio::execution {
namespace {

// T_main: a 3-turn helix of radius 5 mm from z = 0 down to z = −6; T_aux: the circle at −6.
Path helix() {
  std::vector<PathPoint> p;
  const int n = 3 * 72;
  for (int i = 0; i <= n; ++i) {
    const double phi = 2 * M_PI * i / 72.0;
    p.push_back({{5 * std::cos(phi), 5 * std::sin(phi), -6.0 * i / n},
                 Eigen::Quaterniond::Identity(),
                 0,
                 double(i) / n});
  }
  return Path(p);
}

Path circle(double z) {
  std::vector<PathPoint> p;
  for (int i = 0; i <= 72; ++i) {
    const double phi = 2 * M_PI * i / 72.0;
    p.push_back(
        {{5 * std::cos(phi), 5 * std::sin(phi), z}, Eigen::Quaterniond::Identity(), 0, 1.0});
  }
  return Path(p);
}

struct Trace {
  std::vector<ExecutorOutput> out;
  long breakthrough_cycle = -1;
};

// The real skull breaks through at z_bt: perception reports it from then on.
Trace run(Strategy s, double z_bt, const ExecutorParams& params = {}) {
  ClosedLoopExecutor e(s);
  e.load(helix(), circle(-6), Eigen::Vector3d::UnitZ(), params);
  Trace r;
  Eigen::Isometry3d measured = helix().pose_at(0);
  for (int k = 0; k < 60000; ++k) {
    ExecutorInput in;
    in.T_base_tcp = measured;
    if (s != Strategy::kOpenLoop) in.perception_state = measured.translation().z() <= z_bt ? 4 : 3;
    ExecutorOutput o;
    e.step(in, &o);
    if (o.breakthrough && r.breakthrough_cycle < 0) r.breakthrough_cycle = k;
    r.out.push_back(o);
    measured = o.T_base_target;  // ideal tracking
    if (o.phase == Phase::kDone) break;
  }
  return r;
}

TEST(Algorithm2, FeedSwitchesToVSafeAtXiSafeWithinTheAccelerationLimit) {
  const Trace r = run(Strategy::kProjection, -100);  // never breaks through
  bool slowed = false;
  for (size_t k = 1; k < r.out.size(); ++k) {
    const auto& o = r.out[k];
    if (r.out[k - 1].phase == Phase::kIdle) continue;  // the approach to T_main's start
    if (o.phase != Phase::kMain) break;
    EXPECT_LE(std::abs(o.feed_mm_s - r.out[k - 1].feed_mm_s), 2.0 * 0.01 + 1e-12) << "cycle " << k;
    if (o.xi < 0.85 && k > 200) {
      EXPECT_NEAR(o.feed_mm_s, 2.0, 1e-9) << "cycle " << k;
    }
    if (o.xi > 0.95) {
      EXPECT_NEAR(o.feed_mm_s, 1.0, 1e-9) << "cycle " << k;
      slowed = true;
    }
  }
  EXPECT_TRUE(slowed);
  // No breakthrough on T_main: keep watching round T_aux and 10 copies 0.25 mm deeper each,
  // at v_safe, never below T_aux − extra_depth_mm (2.5 mm), then retract without a guess.
  double deepest = 0;
  int residual_cycles = 0;
  for (const auto& o : r.out) {
    deepest = std::min(deepest, o.T_base_target.translation().z());
    if (o.phase == Phase::kResidual) {
      ++residual_cycles;
      EXPECT_LE(o.feed_mm_s, 1.0 + 1e-12);
      EXPECT_FALSE(o.breakthrough);
    }
  }
  EXPECT_NEAR(deepest, -8.5, 1e-9);
  EXPECT_NEAR(residual_cycles * 0.01 * 1.0, 11 * 2 * M_PI * 5, 1.0);  // 11 loops at 1 mm/s
  EXPECT_EQ(r.out.back().phase, Phase::kDone);
  EXPECT_NEAR(r.out.back().T_base_target.translation().z(), -8.5 + 10, 1e-6);
}

TEST(Algorithm2, ProjectionShiftsTAuxByDeltaAndRemovesTheResidualAtVSafe) {
  const Trace r = run(Strategy::kProjection, -4.0);  // the bone is 2 mm thinner than planned
  ASSERT_GE(r.breakthrough_cycle, 0);
  const auto& at = r.out[static_cast<size_t>(r.breakthrough_cycle)];
  EXPECT_EQ(at.phase, Phase::kResidual);
  // δ = [(p_bt − p_ref)·n̂] n̂ with p_bt at z ≈ −4 and T_aux at z = −6: +2 mm along n̂ (up).
  EXPECT_NEAR(at.delta_mm.z(), 2.0, 0.03);
  EXPECT_NEAR(at.delta_mm.head<2>().norm(), 0.0, 1e-12);
  double deepest = 0, travelled = 0;
  Eigen::Vector3d last = at.T_base_target.translation();
  size_t k = static_cast<size_t>(r.breakthrough_cycle) + 1;
  for (; k < r.out.size() && r.out[k].phase == Phase::kResidual; ++k) {
    const auto& o = r.out[k];
    EXPECT_LE(o.feed_mm_s, 1.0 + 1e-12);
    deepest = std::min(deepest, o.T_base_target.translation().z());
    travelled += (o.T_base_target.translation() - last).norm();
    last = o.T_base_target.translation();
  }
  // T_mod runs at the breakthrough depth, never at the planned −6 mm, once round the loop.
  EXPECT_GT(deepest, -4.05);
  EXPECT_NEAR(travelled, 2 * M_PI * 5, 0.2);
  // Then the retract: 10 mm up from where the residual pass ended.
  ASSERT_EQ(r.out.back().phase, Phase::kDone);
  EXPECT_NEAR(r.out.back().T_base_target.translation().z() - last.z(), 10, 1e-6);
}

TEST(Algorithm2, ProjectionGoesDeeperWhenTheBoneIsThickerThanPlanned) {
  ClosedLoopExecutor e(Strategy::kProjection);
  e.load(helix(), circle(-3), Eigen::Vector3d::UnitZ(), {});  // plan says 3 mm, the bone is 4
  const Trace r = [&] {
    Trace out;
    Eigen::Isometry3d measured = helix().pose_at(0);
    for (int k = 0; k < 60000; ++k) {
      ExecutorInput in;
      in.T_base_tcp = measured;
      in.perception_state = measured.translation().z() <= -4.0 ? 4 : 3;
      ExecutorOutput o;
      e.step(in, &o);
      out.out.push_back(o);
      measured = o.T_base_target;
      if (o.phase == Phase::kDone) break;
    }
    return out;
  }();
  ASSERT_TRUE(e.projection().has_value());
  EXPECT_NEAR(e.projection()->delta_mm.z(), -1.0, 0.03);  // δ points into the skull
  EXPECT_NEAR(e.t_mod().points().front().p_mm.z(), -4.0, 0.03);
}

TEST(Algorithm2, ABreakthroughBelowTAuxIsFoundOnTheDeeperSearchPasses) {
  const Trace r = run(Strategy::kProjection, -6.4);  // the bone is 0.4 mm thicker than planned
  ASSERT_GE(r.breakthrough_cycle, 0);
  const auto& at = r.out[static_cast<size_t>(r.breakthrough_cycle)];
  // Found on the way down to the pass 0.5 mm below T_aux (a step is taken gradually, at the
  // plunge feed, not as a jump): δ takes T_mod down to where it happened and no further.
  EXPECT_NEAR(at.delta_mm.z(), -0.4, 0.03);
  double deepest = 0;
  for (const auto& o : r.out) deepest = std::min(deepest, o.T_base_target.translation().z());
  EXPECT_NEAR(deepest, -6.4, 0.03);
  EXPECT_EQ(r.out.back().phase, Phase::kDone);
}

TEST(Algorithm2, StopRetractsAtTheBreakthroughAndLeavesTheResidual) {
  const Trace r = run(Strategy::kStop, -4.0);
  ASSERT_GE(r.breakthrough_cycle, 0);
  // Latched where the tool was when perception said so: the previous cycle's target.
  const auto bt_z =
      r.out[static_cast<size_t>(r.breakthrough_cycle) - 1].T_base_target.translation().z();
  EXPECT_NEAR(bt_z, -4.0, 0.03);
  for (const auto& o : r.out) {
    EXPECT_NE(o.phase, Phase::kResidual);
    EXPECT_NEAR(o.delta_mm.norm(), 0, 1e-12);
  }
  EXPECT_NEAR(r.out.back().T_base_target.translation().z(), bt_z + 10, 1e-6);
}

TEST(Algorithm2, OpenLoopIgnoresPerceptionAndRunsTAuxAsPlanned) {
  const Trace r = run(Strategy::kOpenLoop, -4.0);
  EXPECT_LT(r.breakthrough_cycle, 0);
  double deepest = 0;
  bool residual = false;
  for (const auto& o : r.out) {
    deepest = std::min(deepest, o.T_base_target.translation().z());
    residual |= o.phase == Phase::kResidual;
  }
  EXPECT_TRUE(residual);
  EXPECT_NEAR(deepest, -6.0, 1e-9);  // straight down to the planned inner contour
  EXPECT_EQ(r.out.back().phase, Phase::kDone);
}

TEST(Algorithm2, ProjectionFindsThePointOfTAuxBelowTheBreakthrough) {
  const Path aux = circle(-6);
  const auto p = project_on_aux({0, 5, -4}, aux, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR((p.p_ref_mm - Eigen::Vector3d(0, 5, -6)).norm(), 0, 0.01);
  EXPECT_NEAR(p.s_ref_mm, 2 * M_PI * 5 / 4, 0.05);  // a quarter round
  EXPECT_LT(p.lateral_mm, 0.01);
  EXPECT_NEAR(p.delta_mm.z(), 2.0, 1e-9);
}

TEST(Algorithm2, ParametersAreCheckedWithTheKeyNamed) {
  auto message = [](const char* text) {
    try {
      ExecutorParams::from_json(nlohmann::json::parse(text));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(R"({"v_set_mm_s": -1})").find("v_set_mm_s"), std::string::npos);
  EXPECT_NE(message(R"({"xi_safe": 2})").find("xi_safe"), std::string::npos);
  EXPECT_NE(message(R"({"v_set_mm_s": 1, "v_safe_mm_s": 2})").find("v_safe_mm_s"),
            std::string::npos);
  EXPECT_NE(message(R"({"speed": 1})").find("executor.speed"), std::string::npos);
  EXPECT_NE(message(R"({"extra_depth_mm": 9})").find("extra_depth_mm"), std::string::npos);
  // A shallower search takes the completion cap down with it, unless that is set too.
  EXPECT_EQ(ExecutorParams::from_json(nlohmann::json::parse(R"({"extra_depth_mm": 0.3})"))
                .completion_depth_mm,
            0.3);
  EXPECT_NE(
      message(R"({"extra_depth_mm": 0.3, "completion_depth_mm": 0.4})").find("completion_depth_mm"),
      std::string::npos);
  // … and the ring's (docs/execution.md, completion by the ring), whose keys are checked too.
  EXPECT_EQ(
      ExecutorParams::from_json(nlohmann::json::parse(R"({"extra_depth_mm": 0.3})")).ring_depth_mm,
      0.3);
  EXPECT_NE(message(R"({"extra_depth_mm": 1, "ring_depth_mm": 1.2})").find("ring_depth_mm"),
            std::string::npos);
  EXPECT_NE(message(R"({"ring_fraction": 0})").find("ring_fraction"), std::string::npos);
  EXPECT_NE(message(R"({"ring_excess": -1})").find("ring_excess"), std::string::npos);
  EXPECT_NE(message(R"({"ring_completion": 2})").find("ring_completion"), std::string::npos);
  EXPECT_NE(message(R"({"gate_ring_xi": 1.5})").find("gate_ring_xi"), std::string::npos);
  EXPECT_NE(message(R"({"gate_ring_s": 99})").find("gate_ring_s"), std::string::npos);
  EXPECT_NE(message(R"({"hold_while_ring": 0.5})").find("hold_while_ring"), std::string::npos);
  EXPECT_NE(message(R"({"ring_trust_clearance_mm": -0.1})").find("ring_trust_clearance_mm"),
            std::string::npos);
  // The ring's estimate of the bone left (its switch and the spindle's calibration).
  EXPECT_NE(message(R"({"ring_estimate": 3})").find("ring_estimate"), std::string::npos);
  EXPECT_NE(message(R"({"gate_ring_loud": 0.5})").find("gate_ring_loud"), std::string::npos);
  EXPECT_NE(message(R"({"groove_floor": 2})").find("groove_floor"), std::string::npos);
  EXPECT_NE(message(R"({"ring_gain_at_0": 0})").find("ring_gain_at_0"), std::string::npos);
  EXPECT_NE(message(R"({"ring_decay_mm": -0.8})").find("ring_decay_mm"), std::string::npos);
  EXPECT_NE(message(R"({"ring_max_step_mm": 2})").find("ring_max_step_mm"), std::string::npos);
  EXPECT_NE(message(R"({"ring_side_through_mm": 0.5})").find("ring_side_through_mm"),
            std::string::npos);
  EXPECT_EQ(message(R"({"ring_estimate": 1, "ring_gain_at_0": 40, "ring_decay_mm": 0.7})"),
            "accepted");
  EXPECT_EQ(message(R"({"v_set_mm_s": 1.5})"), "accepted");
}

}  // namespace
}  // namespace cranio::execution

namespace cranio::execution {
namespace {

TEST(Algorithm2, ApproachesTMainsStartInAStraightLineBeforeCutting) {
  ClosedLoopExecutor e(Strategy::kProjection);
  e.load(helix(), circle(-6), Eigen::Vector3d::UnitZ(), {});
  Eigen::Isometry3d measured = helix().pose_at(0);
  measured.translation().z() += 20;  // 20 mm above the first waypoint
  int idle = 0;
  ExecutorOutput o;
  for (int k = 0; k < 1000; ++k) {
    ExecutorInput in;
    in.T_base_tcp = measured;
    in.perception_state = 0;
    e.step(in, &o);
    if (o.phase != Phase::kIdle) break;
    ++idle;
    // On the straight line down, x and y fixed.
    EXPECT_NEAR(o.T_base_target.translation().x(), 5.0, 1e-9);
    EXPECT_NEAR(o.T_base_target.translation().y(), 0.0, 1e-9);
    measured = o.T_base_target;
  }
  EXPECT_EQ(idle, 200);  // 20 mm at 10 mm/s
  EXPECT_EQ(o.phase, Phase::kMain);
}

}  // namespace
}  // namespace cranio::execution
