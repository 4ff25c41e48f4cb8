// Completion by sensing and the breakthrough gate, on a scripted skull with ideal tracking:
// the bone under the contour is uneven (thicker on a few arcs than T_aux assumed); force and
// sound come from what the cutter removes, perception says where the tip is past the bone.
// The executor must go deeper only where perception does not say the tip is through, free
// every arc, never pass the bone by more than a step, and ignore a breakthrough call before it
// has cut through bone.
#include <gtest/gtest.h>
#include <functional>
#include <type_traits>
#include <utility>

#include <cmath>

#include "execution/executor.h"

namespace cranio::execution {
namespace {

constexpr double kR = 5;

Path helix() {  // T_main: 3 turns from z = 0 down to z = −6
  std::vector<PathPoint> p;
  const int n = 3 * 72;
  for (int i = 0; i <= n; ++i) {
    const double phi = 2 * M_PI * i / 72.0;
    p.push_back({{kR * std::cos(phi), kR * std::sin(phi), -6.0 * i / n},
                 Eigen::Quaterniond::Identity(),
                 0,
                 double(i) / n});
  }
  return Path(p);
}

Path circle(double z) {  // T_aux at −6
  std::vector<PathPoint> p;
  for (int i = 0; i <= 72; ++i) {
    const double phi = 2 * M_PI * i / 72.0;
    p.push_back(
        {{kR * std::cos(phi), kR * std::sin(phi), z}, Eigen::Quaterniond::Identity(), 0, 1.0});
  }
  return Path(p);
}

// The bone's underside by angle: −6 (as planned) except for a smooth bump `extra_mm` deeper
// centred at 70° (cosine over ±60°: real inner surfaces have no steps, and the 4 mm ball blurs
// any below its own width).
struct Skull {
  // Bins of 0.1° (the tip moves ~0.12° per cycle at 1 mm/s on R = 5 mm): the cutter's leading
  // edge meets new bone on nearly every cycle, as a real one does.
  static constexpr int kBins = 3600;
  static constexpr int kFootprintBins = 30;  // the cutter's width around the contour, ± 3°
  double extra_mm = 0.45;
  double thicker_mm = 0;  // all round, below the bump: bone thicker than T_aux assumed
  // The last shell this thin is cut without being heard (in the milling simulator deepening a
  // 0.15 mm groove at 1 mm/s is ~0.5 N, under the contact margin): 0 hears everything.
  double silent_shell_mm = 0;
  // The host sends the spindle's 4th and 3rd harmonics (ExecutorInput::ring_amplitude and its
  // reference) as the milling simulator makes them: (0.02 + 0.012 per N) / k, and on the 4th,
  // where `rings`, the thin-plate ring over bone left under a cutting tip (0.25 · exp(−left /
  // 0.8 mm), docs/simulator.md).
  bool sends_ring = false, rings = true;
  std::array<double, kBins> removed{};  // the deepest z cut so far, per bin
  Skull() { removed.fill(1e9); }
  std::pair<double, double> harmonics(const Eigen::Vector3d& p, bool cutting,
                                      double force_n) const {
    const double left_mm = p.z() - underside(bin(p));
    const double ring = rings && cutting && left_mm > 0 ? 0.25 * std::exp(-left_mm / 0.8) : 0.0;
    const double spindle = 0.02 + 0.012 * force_n;
    return {spindle / 4 + ring, spindle / 3};
  }
  static int bin(const Eigen::Vector3d& p) {
    double a = std::atan2(p.y(), p.x()) * 180 / M_PI;
    if (a < 0) a += 360;
    return std::min(kBins - 1, int(a * kBins / 360));
  }
  std::function<double(double deg)> custom_underside;  // replaces the bump when set
  double underside(int b) const {
    if (custom_underside) return custom_underside(b * 360.0 / kBins);
    const double x = (b * 360.0 / kBins - 70.0) / 60.0;
    return -thicker_mm + (std::abs(x) < 1 ? -6 - extra_mm * 0.5 * (1 + std::cos(M_PI * x)) : -6.0);
  }
  // Cuts at p (the tip) over the cutter's footprint; true when it removed bone anywhere in it
  // (what force and sound hear).
  bool cut(const Eigen::Vector3d& p) {
    const double z = p.z();
    if (z >= 0) return false;  // above the outer surface: air
    bool removes = false;
    for (int k = -kFootprintBins; k <= kFootprintBins; ++k) {
      const int b = (bin(p) + k + kBins) % kBins;
      double& r = removed[size_t(b)];
      const double bottom = std::max(z, underside(b));  // bone ends at its underside
      if (bottom < std::min(r, 0.0) - 1e-9 && std::min(r, 0.0) > underside(b) + silent_shell_mm)
        removes = true;
      r = std::min(r, z);
    }
    return removes;
  }
  double worst_residual() const {
    double worst = 0;
    for (int b = 0; b < kBins; ++b) worst = std::max(worst, removed[size_t(b)] - underside(b));
    return worst;
  }
  double worst_penetration() const {
    double worst = 0;
    for (int b = 0; b < kBins; ++b) worst = std::max(worst, underside(b) - removed[size_t(b)]);
    return worst;
  }
};

struct Trace {
  std::vector<ExecutorOutput> out;
  long latched_at = -1;
};

// `state_of(tip, cut, k)`: the perception's call — s_t, or a pair (s_t, O_t[4]) for a filter
// whose state locks while the network's own output does not. Force 4 N while cutting, 0.3 N
// otherwise; sound 0.2 while cutting, 0.03 idle.
// The scripted skull's bump lies 0.45 mm below T_aux: the passes get room for it below T_mod
// (the default cap, 0.35 mm, is tested on its own).
ExecutorParams scripted() {
  ExecutorParams p;
  p.completion_depth_mm = 0.6;
  return p;
}

template <typename State>
Trace run(Skull& skull, State state_of, ExecutorParams params = scripted(),
          const Path& aux = circle(-6), const Path& main = helix()) {
  params.sensed_completion = 1;
  ClosedLoopExecutor e(Strategy::kProjection);
  e.load(main, aux, Eigen::Vector3d::UnitZ(), params);
  Trace r;
  Eigen::Isometry3d measured = main.pose_at(0);
  measured.translation().z() += 5;  // start in air above T_main
  bool rearm = false;
  for (long k = 0; k < 400000; ++k) {
    const bool cutting = skull.cut(measured.translation());
    ExecutorInput in;
    in.T_base_tcp = measured;
    in.force_n = cutting ? 4.0 : 0.3 + 0.05 * std::sin(0.37 * double(k));
    in.sound_rms = cutting ? 0.2 : 0.03;
    if (skull.sends_ring) {
      const auto [ring, reference] = skull.harmonics(measured.translation(), cutting, *in.force_n);
      in.ring_amplitude = ring;
      in.ring_reference_amplitude = reference;
    }
    // A perception that honours the executor's re-arm request takes a fourth argument.
    const auto call = [&] {
      if constexpr (std::is_invocable_v<State, const Eigen::Vector3d&, bool, long, bool>)
        return state_of(measured.translation(), cutting, k, rearm);
      else
        return state_of(measured.translation(), cutting, k);
    }();
    if constexpr (std::is_same_v<std::decay_t<decltype(call)>, std::pair<int, double>>) {
      in.perception_state = call.first;
      in.through_p = call.second;
    } else {
      in.perception_state = call;
    }
    ExecutorOutput o;
    e.step(in, &o);
    rearm = o.rearm_perception;
    if (o.breakthrough && r.latched_at < 0) r.latched_at = k;
    r.out.push_back(o);
    measured = o.T_base_target;  // ideal tracking
    if (o.phase == Phase::kDone) break;
  }
  return r;
}

// Perception that calls the tip through where it is (as a good one does, without a filter that
// locks at the first breakthrough): 4 past the underside, inner cortical in the last 1.5 mm.
auto local_truth(const Skull& skull) {
  return [&skull](const Eigen::Vector3d& p, bool, long) {
    return p.z() <= skull.underside(Skull::bin(p)) ? 4 : p.z() <= -4.5 ? 3 : 2;
  };
}

// How far past the bone an arc may go: a step (0.15 mm) plus what the bump changes across an
// arc and the cutter's footprint either side (15° + 2 × 3°) — an arc keeps deepening while any
// of it is not through, so its shallow end goes that much deeper.
double step_and_slope_mm(const Skull& skull) {
  return 0.15 + skull.extra_mm * 0.5 * M_PI / 60 * 21;
}

TEST(Completion, UnevenBoneIsFollowedArcByArcUntilALoopIsThroughEverywhere) {
  Skull skull;
  const Trace r = run(skull, local_truth(skull));
  ASSERT_GE(r.latched_at, 0);
  EXPECT_EQ(r.out.back().phase, Phase::kDone);
  EXPECT_TRUE(r.out.back().sensed_free) << "no loop was through everywhere";
  EXPECT_GE(r.out.back().pass, 3) << "the thick arcs needed further passes";
  // Every arc freed, none passed by more than step_and_slope_mm.
  EXPECT_LE(skull.worst_residual(), 1e-6);
  EXPECT_LE(skull.worst_penetration(), step_and_slope_mm(skull) + 0.01)
      << skull.worst_penetration();
}

TEST(Completion, AThinShellThatIsNotHeardIsStillCutThrough) {
  // Reproduces the milling simulator's failures with contact as the signal (2026-12-16, local
  // oracle: 9/24 free): the last 0.3 mm of bone under the thick arcs was cut without being
  // heard, the arcs counted as quiet and the loop ended with a shell there. Perception's own
  // through-signal is what decides, so the shell is cut.
  Skull skull;
  skull.silent_shell_mm = 0.3;
  const Trace r = run(skull, local_truth(skull));
  EXPECT_TRUE(r.out.back().sensed_free);
  EXPECT_LE(skull.worst_residual(), 1e-6);
  EXPECT_LE(skull.worst_penetration(), step_and_slope_mm(skull) + 0.01);
}

TEST(Completion, TheNetworksOwnOutputDecidesNotTheFiltersLock) {
  // The ABF locks at 4 after the first breakthrough; its network keeps saying where the tip is.
  // The passes follow O_t[4], so the locked state does not end them early.
  Skull skull;
  long locked_at = -1;
  const Trace r = run(skull, [&](const Eigen::Vector3d& p, bool, long k) {
    const bool through = p.z() <= skull.underside(Skull::bin(p));
    if (through && locked_at < 0) locked_at = k;
    const int state = locked_at >= 0 ? 4 : p.z() <= -4.5 ? 3 : 2;
    return std::pair<int, double>(state, through ? 0.9 : 0.1);
  });
  EXPECT_TRUE(r.out.back().sensed_free);
  EXPECT_GE(r.out.back().pass, 3);
  EXPECT_LE(skull.worst_residual(), 1e-6);
}

TEST(Completion, ANetworkThatNeverSaysThroughAgainGoesNoMoreThanTheCapBelowTMod) {
  // Measured in the milling simulator with the shipped network (2026-12-17): its O_t[4] misses
  // half the through cycles on the passes after T_mod, and with arcs allowed 2.5 mm below T_mod
  // 8 of 24 trials went > 0.5 mm into the dura. Below T_mod the arcs may go only
  // completion_depth_mm (0.35: DESIGN's 0.5 mm injury less the latch's overshoot), whatever
  // perception says.
  Skull skull;
  skull.extra_mm = 0;
  long locked_at = -1;
  const Trace r = run(
      skull,
      [&](const Eigen::Vector3d& p, bool, long k) {
        if (locked_at < 0 && p.z() <= skull.underside(Skull::bin(p))) locked_at = k;
        return std::pair<int, double>(locked_at >= 0 ? 4 : p.z() <= -4.5 ? 3 : 2, 0.0);
      },
      ExecutorParams{});
  ASSERT_GE(r.latched_at, 0);
  const double t_mod_z = -6.0 + r.out.back().delta_mm.z();
  double deepest = 0;
  for (size_t k = size_t(r.latched_at); k < r.out.size(); ++k)
    deepest = std::min(deepest, r.out[k].T_base_target.translation().z());
  EXPECT_GE(deepest, t_mod_z - 0.35 - 1e-6);
  EXPECT_LE(deepest, t_mod_z - 0.25) << "the passes did not use the depth they may";
  EXPECT_LE(skull.worst_penetration(), 0.5);
  EXPECT_FALSE(r.out.back().sensed_free);
}

TEST(Completion, EvenBoneNeedsOnlyTheQuietLoopAfterTMod) {
  Skull skull;
  skull.extra_mm = 0;
  const Trace r = run(skull, local_truth(skull));
  // T_mod hears the wedge T_aux is there to cut, so one more loop a step deeper listens.
  EXPECT_TRUE(r.out.back().sensed_free);
  EXPECT_LE(r.out.back().pass, 2);
  EXPECT_LE(skull.worst_residual(), 1e-6);
  EXPECT_LE(skull.worst_penetration(), 0.15 + 1e-6);
}

TEST(Completion, ABreakthroughCallBeforeAnyBoneIsIgnoredByConstruction) {
  Skull skull;
  // A perception that calls the breakthrough at once — in air, before the first contact.
  const Trace r = run(skull, [&](const Eigen::Vector3d& p, bool, long) {
    return p.z() <= skull.underside(Skull::bin(p)) || p.z() > 0 ? 4 : 2;
  });
  ASSERT_GE(r.latched_at, 0);
  // Latched only after a second of heard cutting: never in air, never in T_main's first second.
  const auto& at = r.out[size_t(r.latched_at)];
  EXPECT_GT(at.xi, 0.3) << "latched at ξ " << at.xi;
  EXPECT_LE(skull.worst_residual(), 1e-6);
}

// A filter's lock as the perception plugin keeps it: set when `lock_now`, released (and
// counted in *rearms) when the executor asks for a re-arm.
struct RearmableLock {
  bool locked = false;
  bool update(bool rearm, bool lock_now, int* rearms) {
    if (rearm && locked) {
      locked = false;
      ++*rearms;
    }
    locked = locked || lock_now;
    return locked;
  }
};

// The closed loop's commonest failure on anatomical skulls (docs/execution.md): the filter
// locks in the diploë, the gate holds the call, and until re-arming existed the held lock was
// taken the moment the gate opened (ξ = 0.6), with 2–6 mm of bone under the tip.
auto locks_in_the_diploe(const Skull& skull, int* rearms) {
  return [&skull, rearms, lock = RearmableLock{}, through = false](const Eigen::Vector3d& p, bool,
                                                                   long, bool rearm) mutable {
    // A burst in the diploë: a false lock.
    const bool locked = lock.update(rearm, p.z() > -1.5 && p.z() <= -1.0, rearms);
    const bool here = p.z() <= skull.underside(Skull::bin(p));
    through = through || here;
    // After the real breakthrough, where the tip is through (as local_truth).
    return through ? (here ? 4 : 3) : locked ? 4 : 2;
  };
}

TEST(Completion, ALockTheGateRefusesIsReleasedAndTheRealBreakthroughIsTheOneLatched) {
  Skull skull;
  int rearms = 0;
  const Trace r = run(skull, locks_in_the_diploe(skull, &rearms));
  ASSERT_GE(r.latched_at, 0);
  const auto& at = r.out[size_t(r.latched_at)];
  EXPECT_GE(rearms, 1);
  EXPECT_EQ(at.refused_calls, 1);  // one false call, however many cycles it was re-made
  // Latched at the underside (T_main reaches −6 at ξ = 1), not where the gate opened.
  EXPECT_GT(at.xi, 0.95) << "latched at ξ " << at.xi;
  EXPECT_LE(skull.worst_residual(), 1e-6);
  EXPECT_FALSE(r.out.back().rearm_perception);
}

TEST(Completion, APerceptionThatCannotBeRearmedIsTakenWhenTheGateOpensAsBefore) {
  Skull skull;
  // The same false lock, from a perception that ignores the request (an older plugin).
  const Trace r = run(skull, [&, locked = false](const Eigen::Vector3d& p, bool, long) mutable {
    if (p.z() > -1.5 && p.z() <= -1.0) locked = true;
    return locked ? 4 : 2;
  });
  ASSERT_GE(r.latched_at, 0);
  const auto& at = r.out[size_t(r.latched_at)];
  EXPECT_EQ(at.refused_calls, 1);  // asked every cycle, counted once
  EXPECT_NEAR(at.xi, 0.6, 0.01);
}

TEST(Completion, APerceptionThatNeverSaysThroughGoesNoDeeperThanTheCap) {
  // A sensor that always hears bone and a perception that never reports the tip through (a
  // fault, or bone far thicker than planned): every pass goes a step deeper, but never more than
  // extra_depth_mm below T_aux, and the executor retracts once the cap is reached.
  ClosedLoopExecutor e(Strategy::kProjection);
  ExecutorParams p;
  p.extra_depth_mm = 0.6;
  p.sensed_completion = 1;
  e.load(helix(), circle(-6), Eigen::Vector3d::UnitZ(), p);
  Eigen::Isometry3d measured = helix().pose_at(0);
  measured.translation().z() += 5;  // in air: the approach learns the idle levels
  double deepest = 0;
  ExecutorOutput o;
  for (long k = 0; k < 400000 && o.phase != Phase::kDone; ++k) {
    ExecutorInput in;
    in.T_base_tcp = measured;
    const bool air = k < 50;
    in.force_n = air ? 0.3 : 5.0;
    in.sound_rms = air ? 0.03 : 0.2;
    in.perception_state = 3;
    e.step(in, &o);
    measured = o.T_base_target;
    deepest = std::min(deepest, measured.translation().z());
  }
  EXPECT_EQ(o.phase, Phase::kDone);
  EXPECT_FALSE(o.sensed_free);
  EXPECT_GE(deepest, -6.0 - 0.6 - 0.03) << "went below T_aux − extra_depth_mm";
  EXPECT_LE(deepest, -6.0 - 0.45) << "the cap was not used";
}

TEST(Completion, ContactNeedsTheAirLevelsFirst) {
  ContactSensor s;
  EXPECT_FALSE(s.in_contact(50, 1)) << "no air level yet";
  for (int i = 0; i < 30; ++i) s.learn_air(0.3 + 0.01 * (i % 3), 0.02);
  EXPECT_TRUE(s.ready());
  EXPECT_FALSE(s.in_contact(0.5, 0.02));
  EXPECT_TRUE(s.in_contact(1.5, 0.02)) << "force above the air level by the margin";
  EXPECT_TRUE(s.in_contact(0.3, 0.05)) << "sound above twice the idle spindle";
}

TEST(Completion, AFewCyclesTouchingBoneDuringTheApproachDoNotRaiseTheAirLevel) {
  // Reproduces the closed craniotomy that heard no contact at 4 N: the approach ended on the
  // bone at T_main's start and its last cycles read 20 N; a mean + 5 sd put the threshold
  // above every cutting force after.
  ContactSensor s;
  for (int i = 0; i < 30; ++i) s.learn_air(i >= 27 ? 20.0 : 0.4 + 0.02 * (i % 4), 0.02);
  ASSERT_TRUE(s.ready());
  EXPECT_LT(s.force_limit_n(), 2.0);
  EXPECT_TRUE(s.in_contact(4.0, 0.02));
  s.learn_air(50, 5);  // once ready the levels stay
  EXPECT_LT(s.force_limit_n(), 2.0);
}

TEST(Completion, AnApproachThatStartsOnTheBoneLearnsNoAirLevelsAndFallsBackToPerception) {
  // Reproduces the spiral trials whose approach ended in the bone (20 N read as "air"): the
  // gate never opened and the oracle's breakthrough was ignored into the dura. Levels are now
  // learned only ≥ 2 mm clear of T_main's start; with none, perception alone decides (as 1.0).
  ClosedLoopExecutor e(Strategy::kProjection);
  e.load(helix(), circle(-6), Eigen::Vector3d::UnitZ(), {});
  Eigen::Isometry3d measured = helix().pose_at(0);  // already at T_main's start
  ExecutorOutput o;
  long latched = -1;
  for (long k = 0; k < 400000 && o.phase != Phase::kDone; ++k) {
    ExecutorInput in;
    in.T_base_tcp = measured;
    in.force_n = 20.0;
    in.sound_rms = 0.2;
    in.perception_state = measured.translation().z() <= -5.0 ? 4 : 2;
    e.step(in, &o);
    if (o.breakthrough && latched < 0) latched = k;
    measured = o.T_base_target;
  }
  EXPECT_GE(latched, 0) << "the breakthrough was ignored";
  EXPECT_FALSE(o.sensed_free);
}

TEST(Completion, ALatchAtALaggingMeasuredPoseDoesNotJumpTheTarget) {
  // The tool lags its command by 0.5 mm: latching the measured pose (the paper's rule) put
  // T_mod's start, or the stop's retract, 0.5 mm from the last command — 50 mm/s in one cycle,
  // which the loop's target-speed monitor trips on. The command now follows at a bounded speed.
  for (const Strategy strategy : {Strategy::kProjection, Strategy::kStop}) {
    ClosedLoopExecutor e(strategy);
    e.load(helix(), circle(-6), Eigen::Vector3d::UnitZ(), {});
    Eigen::Isometry3d measured = helix().pose_at(0);
    measured.translation().z() += 5;
    ExecutorOutput o;
    Eigen::Vector3d last = measured.translation();
    double worst_step = 0;
    for (long k = 0; k < 400000 && o.phase != Phase::kDone; ++k) {
      ExecutorInput in;
      in.T_base_tcp = measured;
      in.perception_state = measured.translation().z() <= -4.0 ? 4 : 2;
      e.step(in, &o);
      if (k > 0) worst_step = std::max(worst_step, (o.T_base_target.translation() - last).norm());
      last = o.T_base_target.translation();
      measured = o.T_base_target;
      measured.translation().z() += 0.5;  // lagging above the command
    }
    EXPECT_EQ(o.phase, Phase::kDone);
    // The fastest the executor moves on purpose is the approach, 10 mm/s.
    EXPECT_LE(worst_step, (1.25 * 10 + 1) * 0.01 + 1e-9) << to_string(strategy);
  }
}

TEST(Completion, APerArcRuleSeesEachArcsThinnestEstimateOfThePassAndCountsTheArcsItHeldBack) {
  ArcMap m;
  m.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  auto at = [](double deg) {
    return Eigen::Vector3d(std::cos(deg * M_PI / 180), std::sin(deg * M_PI / 180), 0);
  };
  for (double d = 0; d < 360; d += 1)  // arcs 0 and 1 cut; arc 1's thinnest reading 0.4 mm
    m.hear(at(d), d < 30, d >= 15 && d < 30 ? 1.0 - 0.02 * (d - 15) : 9.0);
  std::array<double, ArcMap::kArcs> seen;
  seen.fill(-1);
  int capped = 0;
  const int cutting = m.end_pass_by(
      0.5,
      [&](int a, double offset_mm, double thinnest_mm, double) {
        seen[size_t(a)] = thinnest_mm;
        return a == 1 ? offset_mm + thinnest_mm / 2 : offset_mm;  // arc 0 held back
      },
      &capped);
  EXPECT_EQ(cutting, 2);
  EXPECT_EQ(capped, 1);
  EXPECT_DOUBLE_EQ(seen[0], 9.0);
  EXPECT_NEAR(seen[1], 0.72, 1e-9);  // the pass's smallest, at 29°
  EXPECT_EQ(seen[2], -1) << "a quiet arc is not asked";
  EXPECT_NEAR(m.offsets_mm()[1], 0.36, 1e-9);
  EXPECT_EQ(m.offsets_mm()[0], 0.0);
  // The next pass starts with no estimate.
  for (double d = 15; d < 30; d += 1) m.hear(at(d), true);
  m.end_pass_by(
      0.5,
      [&](int a, double offset_mm, double thinnest_mm, double) {
        seen[size_t(a)] = thinnest_mm;
        return offset_mm;
      },
      &capped);
  EXPECT_TRUE(std::isinf(seen[1]));
}

TEST(Completion, ArcOffsetsBlendBetweenArcCentresAndOnlyCuttingArcsDeepen) {
  ArcMap m;
  m.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  auto at = [](double deg) {
    return Eigen::Vector3d(std::cos(deg * M_PI / 180), std::sin(deg * M_PI / 180), 0);
  };
  for (double d = 0; d < 360; d += 1) m.hear(at(d), d >= 45 && d < 60);  // arc 3 only
  int capped = 0;
  EXPECT_EQ(m.end_pass(0.2, 0.15, 1.0, &capped), 1);
  EXPECT_NEAR(m.offset_at(at(52.5)), 0.15, 1e-9);  // arc 3's centre
  EXPECT_NEAR(m.offset_at(at(60)), 0.075, 1e-9);   // halfway to arc 4's centre
  EXPECT_NEAR(m.offset_at(at(200)), 0.0, 1e-9);
  EXPECT_TRUE(m.quiet(at(200)));
  EXPECT_FALSE(m.quiet(at(50)));
}

// A network trained on global labels: locked at 4 from the first breakthrough on, its own
// O_t[4] high wherever the dura is exposed anywhere (docs/execution.md: 69 % false "through"
// on T_mod). Useless per arc; the ring is what the passes follow.
auto globally_through(const Skull& skull) {
  return [&skull, locked = false](const Eigen::Vector3d& p, bool, long) mutable {
    locked = locked || p.z() <= skull.underside(Skull::bin(p));
    return std::pair<int, double>(locked ? 4 : p.z() <= -4.5 ? 3 : 2, locked ? 0.9 : 0.1);
  };
}

ExecutorParams with_ring() {
  ExecutorParams p;
  p.ring_completion = 1;
  p.ring_depth_mm = 1.0;
  return p;
}

TEST(Completion, TheRingIsFollowedArcByArcWhenTheNetworkSaysThroughEverywhere) {
  // The bump under 70° is 0.45 mm deeper than the rest: T_mod leaves a shell there. Only the
  // ring says so (the network's O_t[4] says "through" all round once anything is through).
  Skull skull;
  skull.sends_ring = true;
  const Trace r = run(skull, globally_through(skull), with_ring());
  ASSERT_GE(r.latched_at, 0);
  EXPECT_EQ(r.out.back().phase, Phase::kDone);
  EXPECT_TRUE(r.out.back().sensed_free) << "a loop without a ring ends the passes";
  EXPECT_GE(r.out.back().pass, 3) << "the bump needed further passes";
  // An arc goes deeper only while it rings on 90 % of its cycles: a film may stay at the ends
  // of the bump (DESIGN's flap is free under 0.5 mm).
  EXPECT_LE(skull.worst_residual(), 0.05);
  EXPECT_LE(skull.worst_penetration(), step_and_slope_mm(skull) + 0.01)
      << skull.worst_penetration();
  // Without the ring the same network leaves the shell (and stops: it says "through").
  Skull deaf;
  const Trace d = run(deaf, globally_through(deaf), with_ring());
  EXPECT_GT(deaf.worst_residual(), 0.3);
}

// T_aux at −6 whose points between from_deg and to_deg carry the planner's ball clearance.
Path circle_with_clearance(double from_deg, double to_deg, double clearance_mm) {
  std::vector<PathPoint> p = circle(-6).points();
  for (auto& q : p) {
    double a = std::atan2(q.p_mm.y(), q.p_mm.x()) * 180 / M_PI;
    if (a < 0) a += 360;
    if (a >= from_deg && a <= to_deg) q.clearance_mm = clearance_mm;
  }
  return Path(p);
}

TEST(Completion, AnArcThePlanRaisedForTheBallsSideFollowsTheRingOnlyToTheCompletionCap) {
  // Where the plan raised T_aux so that the ball's side clears an underside sloping across the
  // groove, the ball's lowest point still has bone under it when the side is through: its ring
  // goes on, and following it took the side into the dura (the campaigns' injuries). Those arcs
  // stop at completion_depth_mm (0.35); the bump here is 0.45 mm deep.
  Skull trusted;
  trusted.sends_ring = true;
  const Trace t = run(trusted, globally_through(trusted), with_ring());
  EXPECT_GT(t.out.back().arc_offset_max_mm, 0.4) << "with no clearance the ring is followed";
  Skull steep;
  steep.sends_ring = true;
  const Trace r =
      run(steep, globally_through(steep), with_ring(), circle_with_clearance(10, 130, 0.4));
  ASSERT_GE(r.latched_at, 0);
  EXPECT_EQ(r.out.back().phase, Phase::kDone);
  EXPECT_LE(r.out.back().arc_offset_max_mm, 0.35 + 1e-9);
  // The ring's estimate (on by default) stops the fine steps where it says the side is
  // through (0.3 mm under the lowest point): without it they go on to the cap.
  EXPECT_LT(r.out.back().arc_offset_max_mm, 0.3);
  Skull blind;
  blind.sends_ring = true;
  ExecutorParams no_estimate = with_ring();
  no_estimate.ring_estimate = 0;
  const Trace b =
      run(blind, globally_through(blind), no_estimate, circle_with_clearance(10, 130, 0.4));
  EXPECT_LE(b.out.back().arc_offset_max_mm, 0.35 + 1e-9);
  EXPECT_GE(b.out.back().arc_offset_max_mm, 0.3 - 1e-9) << "it still went down to the cap";
  // A small clearance (the 15° lean's 0.07 mm) trusts the ring as before.
  Skull lean;
  lean.sends_ring = true;
  const Trace l =
      run(lean, globally_through(lean), with_ring(), circle_with_clearance(0, 360, 0.07));
  EXPECT_GT(l.out.back().arc_offset_max_mm, 0.4);
}

// A network that calls the breakthrough with `left_mm` of bone still under the tip and then
// says "through" everywhere (the blind seeds' failures: 2.4 mm left at the call).
auto calls_early(const Skull& skull, double left_mm) {
  return [&skull, left_mm, locked = false](const Eigen::Vector3d& p, bool, long) mutable {
    locked = locked || p.z() - skull.underside(Skull::bin(p)) <= left_mm;
    return std::pair<int, double>(locked ? 4 : p.z() <= -4.5 ? 3 : 2, locked ? 0.9 : 0.1);
  };
}

TEST(Completion, ACallWithTwoMillimetresLeftIsFollowedDownByTheRingsEstimate) {
  // Reproduces the blind seeds 900005 and 900017 (2026-12-25): the call came with 2.4 mm of
  // bone under the tool, T_mod went round 1.4 mm above T_aux, and the ring's fine steps were
  // capped 1.5 mm below it: the flap stayed attached with ~1 mm all round. The ring's estimate
  // of the bone left takes each arc down by half of it per loop, then the fine steps finish.
  for (const double estimate : {0.0, 1.0}) {
    Skull skull;
    skull.sends_ring = true;
    ExecutorParams params;
    params.ring_estimate = estimate;
    const Trace r = run(skull, calls_early(skull, 2.0), params);
    ASSERT_GE(r.latched_at, 0);
    EXPECT_NEAR(r.out.back().delta_mm.z(), 2.0, 0.2) << "T_mod above T_aux";
    EXPECT_EQ(r.out.back().phase, Phase::kDone);
    EXPECT_LE(skull.worst_penetration(), step_and_slope_mm(skull) + 0.01) << estimate;
    if (estimate > 0) {
      EXPECT_TRUE(r.out.back().sensed_free);
      EXPECT_LE(skull.worst_residual(), 0.05);
      EXPECT_LE(r.out.back().pass, 10) << "half the bone left per loop, not 0.15 mm";
    } else {
      EXPECT_GT(skull.worst_residual(), 0.4);
    }
  }
}

TEST(Completion, TheEstimateTakesAnArcThePlanRaisedOnlyToItsClearanceLessTheSidesMargin) {
  // Where the plan raised the ball for its side (0.4 mm here, from 10° to 130°) the estimate
  // stops the arc with the clearance less ring_side_through_mm (0.1) under the lowest point:
  // the side just through, not the ring's silence.
  Skull skull;
  skull.sends_ring = true;
  skull.extra_mm = 0;
  ExecutorParams params;
  params.ring_estimate = 1;
  const Trace r = run(skull, calls_early(skull, 2.0), params, circle_with_clearance(10, 130, 0.4));
  ASSERT_GE(r.latched_at, 0);
  double least_left = 1e9, most_left = 0;
  for (int b = 0; b < Skull::kBins; ++b) {
    const double deg = b * 360.0 / Skull::kBins;
    if (deg < 35 || deg > 105) continue;  // the arcs whose neighbours are raised too
    const double left = skull.removed[size_t(b)] - skull.underside(b);
    least_left = std::min(least_left, left);
    most_left = std::max(most_left, left);
  }
  EXPECT_GE(least_left, 0.3 - 0.1) << "past the clearance";
  EXPECT_LE(most_left, 0.3 + 0.2) << "short of what the estimate allows";
  double trusted_left = 0;  // the trusted arcs are freed
  for (int b = 0; b < Skull::kBins; ++b) {
    const double deg = b * 360.0 / Skull::kBins;
    if (deg > 160 && deg < 340)
      trusted_left = std::max(trusted_left, skull.removed[size_t(b)] - skull.underside(b));
  }
  EXPECT_LE(trusted_left, 0.05);
  EXPECT_LE(skull.worst_penetration(), 0.15 + 0.01);
}

// A plan whose bone is `thin_mm` thinner than 6 mm around 250° (cosine over ±50°): T_main's
// depth at progress ξ is ξ × the planned thickness (the adaptive spiral), T_aux the underside.
double planned_mm(double deg, double thin_mm, double half_width_deg = 50) {
  const double x = (deg - 250.0) / half_width_deg;
  return 6.0 - (std::abs(x) < 1 ? thin_mm * 0.5 * (1 + std::cos(M_PI * x)) : 0.0);
}

Path adaptive_helix(double thin_mm, double half_width_deg = 50) {  // 12 turns: ξ 1/12 a turn
  std::vector<PathPoint> p;
  const int n = 12 * 72;
  for (int i = 0; i <= n; ++i) {
    const double phi = 2 * M_PI * i / 72.0, xi = double(i) / n;
    const double deg = std::fmod(phi * 180 / M_PI, 360.0);
    p.push_back(
        {{kR * std::cos(phi), kR * std::sin(phi), -xi * planned_mm(deg, thin_mm, half_width_deg)},
         Eigen::Quaterniond::Identity(),
         0,
         xi});
  }
  return Path(p);
}

Path planned_underside(double thin_mm, double half_width_deg = 50) {
  std::vector<PathPoint> p = circle(-6).points();
  for (auto& q : p) {
    double a = std::atan2(q.p_mm.y(), q.p_mm.x()) * 180 / M_PI;
    if (a < 0) a += 360;
    q.p_mm.z() = -planned_mm(a, thin_mm, half_width_deg);
  }
  return Path(p);
}

TEST(Completion, WhereTMainCutDeeperThanTModItsArcsStartAtThatFloorAndFollowTheRingOn) {
  // Reproduces the diagnosed 890032 (oracle, 2026-12-25): T_mod is T_aux moved by one δ, and
  // where the plan's bone is thinner than at the call T_main had already cut deeper than
  // that; where the bone there is really as thick as elsewhere (the CT's error) the ball of
  // T_mod passes over its own floor cutting nothing, in silence, which reads as through — the
  // shell under that floor stayed (0.6 mm there). Here the plan says 1.2 mm thinner around
  // 250°, the bone is 6 mm all round (1.2 mm below T_aux there: within the ring's 1.5 mm), the
  // call comes with 1.2 mm left.
  for (const double follow : {0.0, 1.0}) {
    Skull skull;
    skull.sends_ring = true;
    skull.extra_mm = 0;
    ExecutorParams params;
    params.groove_floor = follow;
    const Trace r =
        run(skull, calls_early(skull, 1.2), params, planned_underside(1.2), adaptive_helix(1.2));
    ASSERT_GE(r.latched_at, 0);
    EXPECT_EQ(r.out.back().phase, Phase::kDone);
    EXPECT_LE(skull.worst_penetration(), 0.15 + 0.01) << follow;
    if (follow > 0) {
      // A film under one fine step may stay where an arc rang on less than 90 % of its
      // cycles (the DESIGN's flap is free under 0.5 mm).
      EXPECT_TRUE(r.out.back().sensed_free);
      EXPECT_LE(skull.worst_residual(), 0.15);
    } else {
      EXPECT_GT(skull.worst_residual(), 0.5) << "the shell under T_main's floor";
    }
  }
}

TEST(Completion, WhereTModWouldCutPastTheBoneHeardUnderTMainsFloorItIsRaisedToThere) {
  // Reproduces 930041 and 930046 with the truth for perception (2026-12-25): the call at the
  // first exposure, T_mod one δ above T_aux, and where the plan's bone is thicker than at the
  // call point but the true bone is not, T_mod's first pass went 0.5–0.6 mm into the dura.
  // Here the plan says 9 mm around 250° (6 elsewhere, cosine over ±90°), the bone is 0.7 of
  // the plan outside that bump and 6.4 mm at its top: T_mod (1.8 mm above T_aux) goes 0.8 mm
  // past it there.
  // T_main's floor rang there with 0.1–0.8 mm under it: T_mod goes no deeper than that and a
  // step.
  for (const double follow : {0.0, 1.0}) {
    Skull skull;
    skull.sends_ring = true;
    skull.custom_underside = [](double deg) {
      const double x = (deg - 250.0) / 90.0;
      const double bump = std::abs(x) < 1 ? 0.5 * (1 + std::cos(M_PI * x)) : 0.0;
      return -(4.2 + 2.2 * bump);
    };
    ExecutorParams params;
    params.groove_floor = follow;
    // This spindle's calibration: its idle 4th harmonic is (0.02 + 0.012 × 0.3 N) / 4 (the
    // simulator's has no load in air), so 0.25 at no bone is 42.4 × it.
    params.ring_gain_at_0 = 0.25 / ((0.02 + 0.012 * 0.3) / 4);
    const Trace r = run(skull, local_truth(skull), params, planned_underside(-3.0, 90),
                        adaptive_helix(-3.0, 90));
    ASSERT_GE(r.latched_at, 0);
    EXPECT_EQ(r.out.back().phase, Phase::kDone);
    if (follow > 0) {
      // A fine step past the bone heard, and what the ring's smoothing lags behind on the side
      // where the bone thins along the path (here ~0.3 mm): under the DESIGN's injury.
      EXPECT_LT(skull.worst_penetration(), 0.5);
      EXPECT_LE(skull.worst_residual(), 0.15);
    } else {
      EXPECT_GT(skull.worst_penetration(), 0.5) << "the paper's T_mod, into the dura";
    }
  }
}

TEST(Completion, ACallOnTheSearchPassesIsFollowedDownToTheSearchsOwnFloor) {
  // Reproduces 920000 (2026-12-25): the bone 2.3 mm thicker than T_aux, the call on the
  // second search pass (0.5 mm below T_aux) with 1.8 mm left. The ring's arcs stopped at
  // ring_depth_mm (1.5) below T_mod and 0.3 mm stayed; the search itself was allowed down to
  // extra_depth_mm (2.5) below T_aux on no evidence at all, so the ring may take them there.
  for (const double extra_depth_mm : {2.0, 2.5}) {
    Skull skull;
    skull.sends_ring = true;
    skull.extra_mm = 0;
    skull.thicker_mm = 2.3;
    ExecutorParams params;
    params.extra_depth_mm = extra_depth_mm;
    const Trace r = run(skull, calls_early(skull, 1.9), params);
    ASSERT_GE(r.latched_at, 0);
    EXPECT_LT(r.out.back().delta_mm.z(), -0.3) << "called on the second search pass";
    EXPECT_GT(r.out.back().delta_mm.z(), -0.55);
    EXPECT_EQ(r.out.back().phase, Phase::kDone);
    EXPECT_LE(skull.worst_penetration(), 0.15 + 0.01);
    if (extra_depth_mm > 2.25)
      EXPECT_LE(skull.worst_residual(), 0.15);
    else
      EXPECT_GT(skull.worst_residual(), 0.25) << "the floor 1.5 mm below T_mod, as before";
  }
}

TEST(Completion, ASilentArcIsNeverTakenDeeperSoASkullThatDoesNotRingKeepsItsShell) {
  // The ring is evidence of bone; its absence never sends an arc down, whatever the network
  // says (here it never says "through", which without the ring sends every arc down to the
  // cap). A skull that does not ring (the model's assumption wrong for it) ends after T_mod
  // with a shell, not in the dura.
  Skull skull;
  skull.sends_ring = true;
  skull.rings = false;
  auto never_through = [&skull, locked = false](const Eigen::Vector3d& p, bool, long) mutable {
    locked = locked || p.z() <= skull.underside(Skull::bin(p));
    return std::pair<int, double>(locked ? 4 : 2, 0.0);
  };
  const Trace r = run(skull, never_through, with_ring());
  ASSERT_GE(r.latched_at, 0);
  EXPECT_LE(r.out.back().arc_offset_max_mm, 1e-9);
  EXPECT_LE(skull.worst_penetration(), 0.15 + 1e-6);
}

// A false lock at ξ ≈ 0.7 (z −4.2 to −4.4, re-armable), then the truth where the tip is through.
auto locks_at_07(const Skull& skull, int* rearms) {
  return [&skull, rearms, lock = RearmableLock{}, through = false](const Eigen::Vector3d& p, bool,
                                                                   long, bool rearm) mutable {
    const bool locked = lock.update(rearm, p.z() > -4.4 && p.z() <= -4.2, rearms);
    const bool here = p.z() <= skull.underside(Skull::bin(p));
    through = through || here;
    return through ? (here ? 4 : 3) : locked ? 4 : 2;
  };
}

TEST(Completion, ACallWithNoRingBeforeTheLastTenthOfThePlanIsRefused) {
  // The campaigns' premature calls: the network locks in the diploë past ξ 0.6, with 2–5 mm of
  // bone under the tip, where thin-plate ringing is not heard. The ring gate refuses (and
  // re-arms) them up to ξ 0.9; the real breakthrough, after ringing, is the one latched.
  Skull skull;
  skull.sends_ring = true;
  skull.thicker_mm = 1.5;  // 3.3 mm under the tip at ξ 0.7: too thick to ring
  int rearms = 0;
  const Trace r = run(skull, locks_at_07(skull, &rearms));
  ASSERT_GE(r.latched_at, 0);
  EXPECT_GE(rearms, 1);
  EXPECT_GT(r.out[size_t(r.latched_at)].xi, 0.95) << "a call without a ring was taken";
  // Without the ring (a host that does not send it) the same call is taken at ξ ≈ 0.7.
  Skull deaf;
  deaf.thicker_mm = 1.5;
  int deaf_rearms = 0;
  auto deaf_lock = [&deaf, &deaf_rearms, lock = RearmableLock{}](const Eigen::Vector3d& p, bool,
                                                                 long, bool rearm) mutable {
    const bool locked = lock.update(rearm, p.z() > -4.4 && p.z() <= -4.2, &deaf_rearms);
    return locked || p.z() <= deaf.underside(Skull::bin(p)) ? 4 : 2;
  };
  const Trace d = run(deaf, deaf_lock);
  ASSERT_GE(d.latched_at, 0);
  EXPECT_LT(d.out[size_t(d.latched_at)].xi, 0.8);
}

TEST(Completion, ACallOnAFaintRingIsRefusedWhenTheGateWantsALoudOne) {
  // Reproduces the blind seeds 900029 and 890025 (2026-12-25): calls with 3.3–3.4 mm of bone
  // left, let through by the flicker of a ring at its limit; the ring's estimate has nothing
  // to follow there (no ring after the call) and the flap stays attached. 2.8 mm left here:
  // heard (2.5× the limit), not loud (4×).
  for (const double loud : {0.0, 1.0}) {
    Skull skull;
    skull.sends_ring = true;
    skull.thicker_mm = 1.1;
    int rearms = 0;
    ExecutorParams params;
    params.gate_ring_loud = loud;
    const Trace r = run(skull, locks_at_07(skull, &rearms), params);
    ASSERT_GE(r.latched_at, 0);
    const double xi = r.out[size_t(r.latched_at)].xi;
    if (loud > 0) {
      EXPECT_GE(rearms, 1);
      EXPECT_GT(xi, 0.95) << "a call on a faint ring was taken";
      EXPECT_LE(skull.worst_residual(), 0.05);
    } else {
      EXPECT_LT(xi, 0.8) << "the plain ring gate took it (what the loud one mends)";
    }
    EXPECT_LE(skull.worst_penetration(), step_and_slope_mm(skull) + 0.01) << loud;
  }
}

TEST(Completion, ACallOnRingingBoneWaitsForTheRingToStopAndKeepsItsLock) {
  // The retrained network's premature calls: it locks on the ring of the last tenths (here
  // 0.4 mm left under the tip). The bone rings, so it is not through there: the call is held,
  // its lock kept (no re-arm), and the breakthrough is latched where the ring stops, at the
  // underside. Without the hold (hold_while_ring 0) it is latched with the 0.4 mm still there.
  for (const double hold : {1.0, 0.0}) {
    Skull skull;
    skull.sends_ring = true;
    int rearms = 0;
    auto early = [&skull, &rearms, lock = RearmableLock{}](const Eigen::Vector3d& p, bool, long,
                                                           bool rearm) mutable {
      return lock.update(rearm, p.z() - skull.underside(Skull::bin(p)) <= 0.4, &rearms) ? 4 : 2;
    };
    ExecutorParams params = scripted();
    params.hold_while_ring = hold;
    const Trace r = run(skull, early, params);
    ASSERT_GT(r.latched_at, 0) << "hold " << hold;
    // The latch takes the measured pose, which is the last cycle's target here.
    const Eigen::Vector3d at = r.out[size_t(r.latched_at - 1)].T_base_target.translation();
    const double left_mm = at.z() - skull.underside(Skull::bin(at));
    EXPECT_EQ(rearms, 0) << "hold " << hold;
    if (hold > 0) {
      EXPECT_LE(left_mm, 0.02) << "latched on bone that still rang";
      EXPECT_GE(left_mm, -0.15) << "held past the breakthrough";
    } else {
      EXPECT_NEAR(left_mm, 0.4, 0.05);
    }
    EXPECT_LE(skull.worst_penetration(), step_and_slope_mm(skull) + 1e-6) << "hold " << hold;
  }
}

// One cycle by hand: force (N), the ring's excess over the load's harmonic, and s_t.
struct ByHand {
  ClosedLoopExecutor e{Strategy::kProjection};
  Eigen::Isometry3d measured = helix().pose_at(0);
  ExecutorOutput out;
  ByHand() {
    ExecutorParams p = scripted();
    p.hold_while_ring = 1;  // off by default (docs/execution.md)
    e.load(helix(), circle(-6), Eigen::Vector3d::UnitZ(), p);
    measured.translation().z() += 10;
    while (out.phase != Phase::kMain) step(0.3, 0, 0);  // the approach, in air
  }
  const ExecutorOutput& step(double force_n, double ring, int state) {
    ExecutorInput in;
    in.T_base_tcp = measured;
    in.force_n = force_n;
    in.sound_rms = force_n > 1 ? 0.2 : 0.03;
    const double spindle = 0.02 + 0.012 * force_n;
    in.ring_amplitude = spindle / 4 + ring;
    in.ring_reference_amplitude = spindle / 3;
    in.perception_state = state;
    e.step(in, &out);
    measured = out.T_base_target;
    return out;
  }
  // n cycles; true if the breakthrough was latched in them.
  bool run(int n, double force_n, double ring, int state) {
    for (int k = 0; k < n; ++k)
      if (step(force_n, ring, state).breakthrough) return true;
    return false;
  }
};

TEST(Completion, AHeldCallIsTakenWhenTheLoudRingStopsWhileCuttingAndNotOnOtherSilences) {
  // In air the resonance harmonic is 0.005, the ring's limit 0.003: 0.1 is the loud ring of
  // bone a few tenths thick, 0.006 the faint one of 3–3.5 mm.
  ByHand h;
  ASSERT_FALSE(h.run(150, 4, 0.1, 3)) << "cutting, ringing, inner table";
  EXPECT_FALSE(h.run(30, 4, 0.1, 4)) << "a call while the bone rings is held";
  EXPECT_FALSE(h.run(60, 0.3, 0, 4)) << "silence without cutting says nothing";
  EXPECT_FALSE(h.run(30, 4, 0.1, 4)) << "nor the first cycles of a ring, before it is heard";
  EXPECT_TRUE(h.run(12, 4, 0, 4)) << "the loud ring stopped while cutting: through";
  EXPECT_EQ(h.out.refused_calls, 0) << "a held call keeps its lock";

  ByHand faint;
  ASSERT_FALSE(faint.run(150, 4, 0.006, 3));
  EXPECT_FALSE(faint.run(30, 4, 0.006, 4));
  EXPECT_FALSE(faint.run(100, 4, 0, 4)) << "silence after a faint ring on T_main: thicker bone";
  EXPECT_TRUE(faint.run(30, 4, 0.1, 4) || faint.run(12, 4, 0, 4))
      << "the next loud ring's stop is taken";

  ExecutorParams off = scripted();
  off.hold_while_ring = 0;
  ByHand at_once;
  at_once.e.load(helix(), circle(-6), Eigen::Vector3d::UnitZ(), off);
  at_once.out = ExecutorOutput{};
  while (at_once.out.phase != Phase::kMain) at_once.step(0.3, 0, 0);
  ASSERT_FALSE(at_once.run(150, 4, 0.1, 3));
  EXPECT_TRUE(at_once.run(2, 4, 0.1, 4)) << "without the hold the call is taken at once";
}

TEST(Completion, ASkullThatNeverRingsStillHasItsBreakthroughTakenFromTheLastTenthOn) {
  // The ring gate cannot hold a real breakthrough back past ξ = gate_ring_xi (0.9).
  Skull skull;
  skull.sends_ring = true;
  skull.rings = false;
  const Trace r = run(skull, local_truth(skull));
  ASSERT_GE(r.latched_at, 0);
  EXPECT_GE(r.out[size_t(r.latched_at)].xi, 0.9 - 1e-9);
  EXPECT_LE(skull.worst_penetration(), 0.15 + 1e-6);
}

TEST(Completion, TheRingIsTheResonanceHarmonicAboveWhatTheLoadGivesIt) {
  RingSensor s(0.6, 30);
  EXPECT_FALSE(s.update(1.0, 0.0067, 0.01)) << "no air level yet";
  for (int i = 0; i < 29; ++i) s.learn_air(0.005 + 0.0001 * (i % 3), 0.0067);
  EXPECT_FALSE(s.ready());
  s.learn_air(0.9, 0.0067);  // one loud cycle among thirty does not move the medians
  ASSERT_TRUE(s.ready());
  EXPECT_NEAR(s.ratio(), 0.0051 / 0.0067, 0.02);
  EXPECT_NEAR(s.limit(), 0.6 * 0.0051, 3e-4);
  // Cutting at 5 N lifts both harmonics as 1/k: no ring, though the 4th is 4× its air level.
  const double spindle = 0.02 + 0.012 * 5;
  for (int k = 0; k < 100; ++k) EXPECT_FALSE(s.update(spindle / 4, spindle / 3, 0.01));
  // 3 mm of bone under the tip rings; heard once the smoothing (0.1 s) has followed it.
  int cycles = 0;
  while (!s.update(spindle / 4 + 0.006, spindle / 3, 0.01) && cycles < 100) ++cycles;
  EXPECT_GE(cycles, 3);
  EXPECT_LE(cycles, 15);
  // One loud cycle in cutting noise is not a ring.
  for (int k = 0; k < 100; ++k) s.update(spindle / 4, spindle / 3, 0.01);
  EXPECT_FALSE(s.update(spindle / 4 + 0.01, spindle / 3, 0.01));
  s.learn_air(1.0, 0.0067);  // once ready the levels stay
  EXPECT_NEAR(s.limit(), 0.6 * 0.0051, 3e-4);
}

}  // namespace
}  // namespace cranio::execution
