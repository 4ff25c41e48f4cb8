// The control loop with real plugins through the ABI: the sim hardware, the cma perception and
// the projection / open_loop executors on a small planned window. A run completes with every
// cycle's telemetry; e-stop takes effect within one cycle; the force limit, the depth guard and
// pause behave; a fault always leaves the hardware safe-stopped with a stated reason.
#include "session/control_loop.h"

#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>

#include "phantom/phantom_skull.h"
#include "planning/plan_abi.h"
#include "planning/planner.h"

namespace cranio::session {
namespace {

using plugins::PluginHost;
using plugins::PluginInstance;

// Starts the loop and keeps every telemetry frame it publishes until it ends.
std::vector<TelemetryFrame> run_collecting(ControlLoop& loop) {
  loop.start();
  std::vector<TelemetryFrame> frames;
  TelemetryFrame f;
  while (loop.state() == LoopState::kRunning || loop.state() == LoopState::kPaused)
    while (loop.pop(&f)) frames.push_back(f);
  loop.join();
  while (loop.pop(&f)) frames.push_back(f);
  return frames;
}

// A simulation shares the CPU with whatever else runs (parallel tests on a 2-core CI machine):
// its plugin budget is a simulator's 1 s of CPU time, as sessions give it (50 ms of wall time
// is a real robot's).
LoopLimits sim_limits() {
  LoopLimits l;
  l.plugin_budget_ms = 1000;
  l.budget_on_thread_cpu = true;
  return l;
}

class ControlLoopTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const phantom::PhantomSkull skull{phantom::PhantomParams{}};
    planning::PlanRequest req;
    req.center_mm = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
    req.radius_mm = 3;
    req.depth_per_turn_mm = 1.5;
    plan_ = planning::plan(skull.mesh(), req);
  }
  void SetUp() override {
    host_ = std::make_unique<PluginHost>(std::filesystem::temp_directory_path());
    for (const char* so : {"hardware_sim.so", "perception_cma.so", "executor_projection.so",
                           "executor_open_loop.so"})
      ASSERT_TRUE(host_->load_file(std::string(CRANIO_PLUGIN_DIR) + "/" + so)) << so;
    sim_ = std::make_unique<PluginInstance>(
        plugin("sim"), R"({"seed": 2, "window": {"half_width_mm": 6, "radius_mm": 3}})");
    CranioError err{};
    ASSERT_EQ(sim_->hardware()->start(sim_->get(), &err), CRANIO_OK) << err.message;
    cma_ = std::make_unique<PluginInstance>(plugin("cma"), "");
  }
  const plugins::LoadedPlugin& plugin(const std::string& name) const {
    for (const auto& p : host_->loaded())
      if (p.name == name) return p;
    throw std::runtime_error("not loaded: " + name);
  }
  std::unique_ptr<PluginInstance> executor(const std::string& name) {
    auto e = std::make_unique<PluginInstance>(plugin(name), "");
    const auto main = planning::to_abi(plan_.main_path), aux = planning::to_abi(plan_.aux_path);
    const CranioTrajectory tm{main.data(), main.size()}, ta{aux.data(), aux.size()};
    // The sim's default base_to_model: model origin at (550, 0, 150) in the base frame.
    const double T[16] = {1, 0, 0, 550, 0, 1, 0, 0, 0, 0, 1, 150, 0, 0, 0, 1};
    const std::string params = nlohmann::json{{"v_set_mm_s", 4},
                                              {"v_safe_mm_s", 2},
                                              {"n_model", {plan_.n.x(), plan_.n.y(), plan_.n.z()}}}
                                   .dump();
    CranioError err{};
    EXPECT_EQ(e->executor()->load(e->get(), &tm, &ta, T, params.data(), params.size(), &err),
              CRANIO_OK)
        << err.message;
    return e;
  }
  // An open-loop run back to back with these limits, to its end.
  std::pair<LoopState, std::string> run_open_loop(const LoopLimits& limits) {
    auto ex = executor("open_loop");
    LoopOptions o;
    o.realtime = false;
    ControlLoop loop(*sim_, nullptr, *ex, limits, o);
    loop.start();
    loop.join();
    return {loop.state(), loop.reason()};
  }
  static inline planning::PlanResult plan_;
  std::unique_ptr<PluginHost> host_;
  std::unique_ptr<PluginInstance> sim_, cma_;
};

TEST_F(ControlLoopTest, AnOpenLoopRunCompletesWithTelemetryForEveryCycle) {
  auto ex = executor("open_loop");
  LoopOptions o;
  o.realtime = false;
  ControlLoop loop(*sim_, nullptr, *ex, sim_limits(), o);
  const std::vector<TelemetryFrame> frames = run_collecting(loop);
  ASSERT_EQ(loop.state(), LoopState::kDone) << loop.reason();
  const auto s = loop.stats();
  EXPECT_EQ(frames.size() + s.dropped_frames, s.cycles);
  bool main = false, residual = false, retract = false;
  for (const auto& x : frames) {
    main |= x.phase == CRANIO_PHASE_MAIN;
    residual |= x.phase == CRANIO_PHASE_RESIDUAL;
    retract |= x.phase == CRANIO_PHASE_RETRACT;
  }
  EXPECT_TRUE(main && residual && retract);
  EXPECT_EQ(frames.back().phase, CRANIO_PHASE_DONE);
  for (size_t i = 1; i < frames.size(); ++i) EXPECT_EQ(frames[i].cycle, frames[i - 1].cycle + 1);
}

TEST_F(ControlLoopTest, EmergencyStopTakesEffectWithinOneCycle) {
  auto ex = executor("projection");
  ControlLoop loop(*sim_, cma_.get(), *ex, sim_limits(), {});  // real time, 100 Hz
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  TelemetryFrame f;
  uint64_t seen = 0;
  while (loop.pop(&f)) seen = f.cycle;
  const auto t0 = std::chrono::steady_clock::now();
  loop.estop();
  // Bounded: a broken e-stop fails the test instead of hanging it.
  while (loop.state() != LoopState::kAborted &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5))
    std::this_thread::yield();
  ASSERT_EQ(loop.state(), LoopState::kAborted) << "the e-stop did not stop the loop in 5 s";
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  loop.join();
  EXPECT_EQ(loop.reason(), "emergency stop");
  const auto s = loop.stats();
  // At most the cycle in flight and the one already due ran after the request; in time that
  // is one 10 ms period plus scheduling (generous: ctest runs suites side by side).
  EXPECT_LE(s.cycles - (seen + 1), 2u);
  EXPECT_LE(ms, 50.0) << "e-stop took " << ms << " ms";
  EXPECT_GT(s.cycles, 20u);
  EXPECT_LT(s.lateness_p99_ms, 5.0);
}

TEST_F(ControlLoopTest, TheForceLimitTripsIntoAFaultWithTheReason) {
  LoopLimits limits = sim_limits();
  limits.max_force_n = 0.5;  // any real cut exceeds this
  const auto [state, reason] = run_open_loop(limits);
  EXPECT_EQ(state, LoopState::kFault);
  EXPECT_NE(reason.find("force limit"), std::string::npos) << reason;
}

TEST_F(ControlLoopTest, TheDepthGuardRefusesATargetBelowTheFloor) {
  LoopLimits limits = sim_limits();
  limits.depth_axis = plan_.n;  // base and model frames are parallel here
  // The floor 1 mm above T_aux's deepest point: the plan itself must trip it.
  double deepest = 1e9;
  for (const auto& w : plan_.aux_path)
    deepest = std::min(deepest, (w.position_mm + Eigen::Vector3d(550, 0, 150)).dot(plan_.n));
  limits.depth_floor_mm = deepest + 1.0;
  const auto [state, reason] = run_open_loop(limits);
  EXPECT_EQ(state, LoopState::kFault);
  EXPECT_NE(reason.find("depth guard"), std::string::npos) << reason;
}

TEST_F(ControlLoopTest, PauseHoldsThePoseAndResumeContinues) {
  auto ex = executor("projection");
  ControlLoop loop(*sim_, cma_.get(), *ex, sim_limits(), {});
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  loop.pause();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  TelemetryFrame f;
  while (loop.pop(&f)) {
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::vector<TelemetryFrame> held;
  while (loop.pop(&f)) held.push_back(f);
  EXPECT_EQ(loop.state(), LoopState::kPaused);
  ASSERT_GT(held.size(), 10u);
  for (const auto& x : held) EXPECT_EQ(x.target, held.front().target) << "moved while paused";
  loop.resume();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(loop.state(), LoopState::kRunning);
  loop.abort();
  loop.join();
  EXPECT_EQ(loop.state(), LoopState::kAborted);
}

}  // namespace
}  // namespace cranio::session

namespace cranio::session {
namespace {

// The monitors that need a misbehaving device, with the scripted fake hardware.
class FakeHardwareLoop : public ::testing::Test {
 protected:
  void SetUp() override {
    host_ = std::make_unique<plugins::PluginHost>(std::filesystem::temp_directory_path());
    ASSERT_TRUE(host_->load_file(std::string(CRANIO_FAKE_DIR) + "/fake_hardware.so"));
    ASSERT_TRUE(host_->load_file(std::string(CRANIO_PLUGIN_DIR) + "/executor_open_loop.so"));
  }
  LoopState run(const std::string& hw_config, std::string* reason, long* safe_stops) {
    plugins::PluginInstance hw(host_->loaded()[0], hw_config);
    plugins::PluginInstance ex(host_->loaded()[1], "");
    // A straight 20 mm line down and a short one back: enough cycles for the scripts.
    std::vector<CranioWaypoint> line(21), back(2);
    for (int i = 0; i <= 20; ++i)
      line[size_t(i)].pose = {{0, 0, 100.0 - i}, {0, 1, 0, 0}}, line[size_t(i)].progress = i / 20.0;
    back[0].pose = {{0, 0, 80}, {0, 1, 0, 0}};
    back[1].pose = {{1, 0, 80}, {0, 1, 0, 0}};
    const CranioTrajectory tm{line.data(), line.size()}, ta{back.data(), back.size()};
    const double T[16] = {1, 0, 0, 550, 0, 1, 0, 0, 0, 0, 1, 150, 0, 0, 0, 1};
    CranioError err{};
    const std::string params = R"({"n_model": [0, 0, 1]})";
    EXPECT_EQ(ex.executor()->load(ex.get(), &tm, &ta, T, params.data(), params.size(), &err),
              CRANIO_OK)
        << err.message;
    LoopOptions o;
    o.realtime = false;
    ControlLoop loop(hw, nullptr, ex, sim_limits(), o);
    loop.start();
    loop.join();
    *reason = loop.reason();
    CranioBuffer b{nullptr, 0};
    EXPECT_EQ(hw.hardware()->truth(hw.get(), &b, &err), CRANIO_OK);
    *safe_stops = nlohmann::json::parse(hw.take(b))["safe_stops"].get<long>();
    return loop.state();
  }
  std::unique_ptr<plugins::PluginHost> host_;
};

// ABI 1.2: when the executor refuses perception's lock it asks for a re-arm, and the host calls
// perception's rearm() before the next cycle — once per request, never without one.
TEST(RearmLoop, TheHostRearmsPerceptionWhenTheExecutorAsksAndOnlyThen) {
  plugins::PluginHost host(std::filesystem::temp_directory_path());
  for (const char* so : {"fake_hardware.so", "wild_executor.so", "locked_perception.so"})
    ASSERT_TRUE(host.load_file(std::string(CRANIO_FAKE_DIR) + "/" + so)) << so;
  auto find = [&](const std::string& name) -> const plugins::LoadedPlugin& {
    for (const auto& p : host.loaded())
      if (p.name == name) return p;
    throw std::runtime_error("not loaded: " + name);
  };
  plugins::PluginInstance hw(find("fixture-fake-hardware"), "");
  plugins::PluginInstance ex(find("fixture-wild-executor"), "");
  plugins::PluginInstance pc(find("fixture-locked-perception"), "");
  CranioWaypoint w{};
  w.pose = {{0, 0, 100}, {0, 1, 0, 0}};
  const CranioTrajectory t{&w, 1};
  const double T[16] = {1, 0, 0, 550, 0, 1, 0, 0, 0, 0, 1, 150, 0, 0, 0, 1};
  const std::string params = R"({"rearm_after": 10, "done_after": 40})";
  CranioError err{};
  ASSERT_EQ(ex.executor()->load(ex.get(), &t, &t, T, params.data(), params.size(), &err), CRANIO_OK)
      << err.message;
  LoopOptions o;
  o.realtime = false;
  ControlLoop loop(hw, &pc, ex, sim_limits(), o);
  const std::vector<TelemetryFrame> frames = run_collecting(loop);
  ASSERT_EQ(loop.state(), LoopState::kDone) << loop.reason();
  ASSERT_GT(frames.size(), 30u);
  for (const auto& x : frames) {
    if (x.state < 0) continue;  // before perception runs
    // Asked from the executor's step 10 (cycle 10) on, every cycle: the perception is locked
    // until then, and has seen exactly one re-arm per request before each later cycle.
    const long rearms = std::lround(x.raw[1]);
    EXPECT_EQ(rearms, std::max(0L, long(x.cycle) - 10)) << "cycle " << x.cycle;
    EXPECT_EQ(x.locked, x.cycle <= 10 ? 1 : 0) << "cycle " << x.cycle;
  }
}

TEST_F(FakeHardwareLoop, EveryDeviceProblemEndsInASafeStopWithItsReason) {
  std::string reason;
  long stops = 0;
  EXPECT_EQ(run(R"({"stall_after": 50})", &reason, &stops), LoopState::kFault);
  EXPECT_EQ(reason.rfind("sensor feedback is stale: sequence 50", 0), 0u) << reason;
  EXPECT_EQ(stops, 1);
  EXPECT_EQ(run(R"({"fail_after": 40})", &reason, &stops), LoopState::kFault);
  EXPECT_EQ(reason, "hardware cycle failed: scripted link failure");
  EXPECT_EQ(stops, 1);
  EXPECT_EQ(run(R"({"unhealthy_after": 30})", &reason, &stops), LoopState::kFault);
  EXPECT_EQ(reason, "hardware reports a fault: scripted drive fault");
  EXPECT_EQ(stops, 1);
  // A well-behaved device: the run ends done, and the loop still leaves it stopped.
  EXPECT_EQ(run("", &reason, &stops), LoopState::kDone);
  EXPECT_EQ(stops, 1);
}

}  // namespace
}  // namespace cranio::session
