// Fault injection through the real control loop and the plugin ABI: scripted hardware and a
// scripted executor feed it NaN/Inf feedback and targets, throw, block past their budget,
// overrun their buffers, turn too fast, drift off the path. Each run must end in a fault with
// its reason stated and the hardware safe-stopped — never in std::terminate, never by running on.
#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "session/control_loop.h"

namespace cranio::session {
namespace {

using plugins::PluginHost;
using plugins::PluginInstance;
using Clock = std::chrono::steady_clock;

class FaultInjection : public ::testing::Test {
 protected:
  void SetUp() override {
    host_ = std::make_unique<PluginHost>(std::filesystem::temp_directory_path());
    for (const char* so : {"fake_hardware.so", "wild_executor.so"})
      ASSERT_TRUE(host_->load_file(std::string(CRANIO_FAKE_DIR) + "/" + so)) << so;
    ASSERT_TRUE(host_->load_file(std::string(CRANIO_PLUGIN_DIR) + "/executor_projection.so"));
  }
  const plugins::LoadedPlugin& plugin(const std::string& name) const {
    const auto* p = host_->find(name);
    if (!p) throw std::runtime_error("not loaded: " + name);
    return *p;
  }
  std::unique_ptr<PluginInstance> hardware(const nlohmann::json& config) {
    auto hw = std::make_unique<PluginInstance>(plugin("fixture-fake-hardware"), config.dump());
    CranioError err{};
    EXPECT_EQ(hw->hardware()->start(hw->get(), &err), CRANIO_OK);
    return hw;
  }
  std::unique_ptr<PluginInstance> executor(const nlohmann::json& params) {
    auto ex = std::make_unique<PluginInstance>(plugin("fixture-wild-executor"), "");
    const std::string p = params.dump();
    CranioError err{};
    EXPECT_EQ(ex->executor()->load(ex->get(), nullptr, nullptr, nullptr, p.data(), p.size(), &err),
              CRANIO_OK);
    return ex;
  }
  static long safe_stops(PluginInstance& hw) {
    CranioBuffer b{nullptr, 0};
    CranioError err{};
    EXPECT_EQ(hw.hardware()->truth(hw.get(), &b, &err), CRANIO_OK);
    return nlohmann::json::parse(hw.take(b)).value("safe_stops", -1L);
  }
  struct Outcome {
    LoopState state;
    std::string reason;
    long safe_stops;
    uint64_t cycles;
    double seconds;
  };
  // Runs to its end (bounded) and reports how it ended.
  // A generous budget (1 s) unless a test is about the budget: a loaded CI machine may
  // deschedule the loop for tens of ms.
  static LoopLimits roomy() {
    LoopLimits l;
    l.plugin_budget_ms = 1000;
    return l;
  }
  Outcome run(const nlohmann::json& hw_config, const nlohmann::json& ex_params,
              LoopLimits limits = roomy(), bool realtime = false) {
    auto hw = hardware(hw_config);
    auto ex = executor(ex_params);
    limits.joint_limit_rad.assign(7, 2.9);
    LoopOptions o;
    o.realtime = realtime;
    o.max_cycles = 3000;
    const auto t0 = Clock::now();
    ControlLoop loop(*hw, nullptr, *ex, limits, o);
    loop.start();
    EXPECT_TRUE(loop.wait_exit(std::chrono::seconds(20))) << "the loop did not end";
    loop.join();
    TelemetryFrame f;
    uint64_t n = 0;
    while (loop.pop(&f)) ++n;
    return {loop.state(), loop.reason(), safe_stops(*hw), n,
            std::chrono::duration<double>(Clock::now() - t0).count()};
  }
  std::unique_ptr<PluginHost> host_;
};

::testing::AssertionResult faulted(const auto& o, const std::string& reason_part) {
  if (o.state != LoopState::kFault)
    return ::testing::AssertionFailure()
           << "ended " << to_string(o.state) << " (" << o.reason << "), not in a fault";
  if (o.reason.find(reason_part) == std::string::npos)
    return ::testing::AssertionFailure()
           << "reason '" << o.reason << "' lacks '" << reason_part << "'";
  if (o.safe_stops < 1) return ::testing::AssertionFailure() << "the hardware was not safe-stopped";
  return ::testing::AssertionSuccess();
}

TEST_F(FaultInjection, ACleanRunEndsDoneAndStopsTheHardware) {
  const auto o = run(nlohmann::json::object(), {{"done_after", 20}});
  EXPECT_EQ(o.state, LoopState::kDone) << o.reason;
  EXPECT_GE(o.safe_stops, 1);
}

TEST_F(FaultInjection, NonFiniteFeedbackTripsWhateverFieldItIsIn) {
  for (const char* field : {"force", "joint", "tcp", "time", "audio"}) {
    SCOPED_TRACE(field);
    const auto o = run({{"nan_after", 15}, {"nan_field", field}}, nlohmann::json::object());
    EXPECT_TRUE(faulted(o, "non-finite"));
    EXPECT_LE(o.cycles, 16u) << "it ran on after the NaN";
  }
}

TEST_F(FaultInjection, ANaNForceSampleDoesNotDisableTheForceLimit) {
  // std::max(f, NaN) keeps f: a NaN between samples was invisible to the old monitor.
  const auto o = run({{"nan_after", 3}, {"nan_field", "force"}}, nlohmann::json::object());
  EXPECT_TRUE(faulted(o, "non-finite F/T sample"));
}

TEST_F(FaultInjection, MoreSamplesThanTheBufferHoldsIsAFault) {
  EXPECT_TRUE(faulted(run({{"overcount_after", 5}}, {}), "more samples than the buffers hold"));
}

TEST_F(FaultInjection, NonFiniteOrInvalidTargetsNeverReachTheHardware) {
  EXPECT_TRUE(faulted(run(nlohmann::json::object(), {{"nan_after", 10}}), "non-finite target"));
  EXPECT_TRUE(faulted(run(nlohmann::json::object(), {{"bad_quaternion_after", 10}}),
                      "invalid orientation"));
  EXPECT_TRUE(faulted(run(nlohmann::json::object(), {{"bad_feed_after", 10}}), "invalid feed"));
}

TEST_F(FaultInjection, TurningOrJumpingTooFastTrips) {
  EXPECT_TRUE(faulted(run(nlohmann::json::object(), {{"spin_after", 10}}), "angular rate"));
  EXPECT_TRUE(faulted(run(nlohmann::json::object(), {{"jump_after", 10}}), "target speed"));
}

TEST_F(FaultInjection, ATcpThatLeavesItsTargetTripsTheTrackingMonitor) {
  const auto o = run({{"drift_after", 10}}, nlohmann::json::object());
  EXPECT_TRUE(faulted(o, "tracking error"));
}

TEST_F(FaultInjection, APluginThatThrowsEndsInAFaultNotTerminate) {
  EXPECT_TRUE(faulted(run({{"throw_after", 7}}, {}), "scripted exception"));
  EXPECT_TRUE(
      faulted(run(nlohmann::json::object(), {{"throw_after", 7}}), "scripted executor exception"));
}

TEST_F(FaultInjection, ACallThatOverrunsItsBudgetTripsWhenItReturns) {
  LoopLimits limits;
  limits.plugin_budget_ms = 30;
  const auto o = run(nlohmann::json::object(), {{"block_after", 5}, {"block_ms", 80}}, limits);
  EXPECT_TRUE(faulted(o, "executor step"));
}

TEST_F(FaultInjection, TheWatchdogStopsTheHardwareWhileACallIsStillBlocked) {
  LoopLimits limits;
  limits.plugin_budget_ms = 50;
  auto hw = hardware({{"block_after", 5}, {"block_ms", 2000}});
  auto ex = executor(nlohmann::json::object());
  limits.joint_limit_rad.assign(7, 2.9);
  LoopOptions o;
  o.realtime = false;
  ControlLoop loop(*hw, nullptr, *ex, limits, o);
  const auto t0 = Clock::now();
  loop.start();
  // The watchdog ends the loop and safe-stops the hardware long before the call returns.
  while (loop.state() != LoopState::kFault && Clock::now() - t0 < std::chrono::seconds(1))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(loop.state(), LoopState::kFault);
  EXPECT_LT(s, 1.0);
  EXPECT_NE(loop.reason().find("watchdog"), std::string::npos) << loop.reason();
  EXPECT_GE(safe_stops(*hw), 1) << "safe_stop must come from the watchdog thread";
  EXPECT_FALSE(loop.wait_exit(std::chrono::milliseconds(10))) << "the call is still blocked";
  loop.join();  // returns once the call does
  EXPECT_EQ(loop.state(), LoopState::kFault) << "the end the watchdog wrote is kept";
}

// A simulation's budget runs on the control thread's CPU time: a call that spins trips, a
// machine that stalls the process does not; a call that blocks trips at the hang limit.
LoopLimits simulation_budget(double budget_ms, double hang_ms) {
  LoopLimits l;
  l.plugin_budget_ms = budget_ms;
  l.budget_on_thread_cpu = true;
  l.hang_wall_ms = hang_ms;
  return l;
}

TEST_F(FaultInjection, OnTheCpuClockACallThatSpinsPastItsBudgetTrips) {
  const auto o = run(nlohmann::json::object(), {{"busy_after", 5}, {"busy_ms", 120}},
                     simulation_budget(40, 10'000));
  EXPECT_TRUE(faulted(o, "executor step")) << o.reason;
  EXPECT_NE(o.reason.find("of CPU"), std::string::npos) << o.reason;
}

TEST_F(FaultInjection, OnTheCpuClockACallThatSleepsIsNotAnOverrunButABlockedOneIs) {
  // 150 ms asleep costs no CPU: within a 40 ms CPU budget (a stalled machine looks like this).
  const auto slept =
      run(nlohmann::json::object(), {{"block_after", 5}, {"block_ms", 150}, {"done_after", 20}},
          simulation_budget(40, 10'000));
  EXPECT_EQ(slept.state, LoopState::kDone) << slept.reason;
  // Asleep past the hang limit: tripped as blocked, by the watchdog before the call returns.
  const auto blocked = run(nlohmann::json::object(), {{"block_after", 5}, {"block_ms", 3000}},
                           simulation_budget(40, 200));
  EXPECT_TRUE(faulted(blocked, "watchdog")) << blocked.reason;
  EXPECT_NE(blocked.reason.find("blocked"), std::string::npos) << blocked.reason;
  EXPECT_GE(blocked.safe_stops, 1);
}

TEST_F(FaultInjection, ALatchedEstopRaisedBeforeTheLoopStartsStopsItsFirstCycle) {
  auto hw = hardware(nlohmann::json::object());
  auto ex = executor(nlohmann::json::object());
  LoopLimits limits = roomy();
  limits.joint_limit_rad.assign(7, 2.9);
  std::atomic<bool> latch{true};
  LoopOptions o;
  o.realtime = false;
  o.estop_latch = &latch;
  ControlLoop loop(*hw, nullptr, *ex, limits, o);
  loop.start();
  ASSERT_TRUE(loop.wait_exit(std::chrono::seconds(5)));
  loop.join();
  EXPECT_EQ(loop.state(), LoopState::kAborted);
  EXPECT_EQ(loop.reason(), "emergency stop");
  EXPECT_EQ(loop.stopped_at_cycle(), 0u);
  TelemetryFrame f;
  EXPECT_FALSE(loop.pop(&f)) << "no cycle may run under a latched e-stop";
}

TEST_F(FaultInjection, TheProjectionExecutorRefusesANonFinitePoseWithAStatus) {
  // The breakthrough cycle with a NaN pose used to throw out of Path::translated through the C
  // ABI (std::terminate); now it is an error status like any other.
  PluginInstance ex(plugin("projection"), "");
  std::vector<CranioWaypoint> wp(8);
  for (size_t i = 0; i < wp.size(); ++i) {
    const double phi = 2 * M_PI * double(i) / double(wp.size() - 1);
    wp[i].pose = {{5 * std::cos(phi), 5 * std::sin(phi), -double(i) * 0.1}, {1, 0, 0, 0}};
    wp[i].progress = double(i) / double(wp.size() - 1);
  }
  const CranioTrajectory t{wp.data(), wp.size()};
  const double T[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  CranioError err{};
  ASSERT_EQ(ex.executor()->load(ex.get(), &t, &t, T, "{}", 2, &err), CRANIO_OK) << err.message;
  CranioExecutorInput in{};
  in.struct_size = sizeof in;
  in.dt_s = 0.01;
  in.T_base_tcp = {{std::nan(""), 0, 0}, {1, 0, 0, 0}};
  CranioPerceptionOutput po{};
  po.struct_size = sizeof po;
  po.state = CRANIO_STATE_BREAKTHROUGH;
  in.perception = &po;
  CranioExecutorOutput out{};
  out.struct_size = sizeof out;
  EXPECT_NE(ex.executor()->step(ex.get(), &in, &out, &err), CRANIO_OK);
  EXPECT_NE(std::string(err.message).find("not finite"), std::string::npos) << err.message;
}

// The ring fields (ABI 1.4) reach the executor only from a host whose input holds them: the same
// breakthrough call at ξ ≈ 0.7 over bone that does not ring is refused (re-armed) by the ring
// gate from a 1.4 host, and taken from a 1.3 host, whose input ends before them.
TEST_F(FaultInjection, TheRingGateSeesTheRingOnlyFromAHostThatSendsIt) {
  for (const bool v14 : {true, false}) {
    PluginInstance ex(plugin("projection"), "");
    std::vector<CranioWaypoint> helix(3 * 72 + 1), circle(73);
    for (size_t i = 0; i < helix.size(); ++i) {
      const double phi = 2 * M_PI * double(i) / 72;
      helix[i].pose = {{5 * std::cos(phi), 5 * std::sin(phi), -6.0 * double(i) / 216}, {1, 0, 0, 0}};
      helix[i].progress = double(i) / 216;
    }
    for (size_t i = 0; i < circle.size(); ++i) {
      const double phi = 2 * M_PI * double(i) / 72;
      circle[i].pose = {{5 * std::cos(phi), 5 * std::sin(phi), -6.0}, {1, 0, 0, 0}};
      circle[i].progress = 1;
    }
    const CranioTrajectory main_path{helix.data(), helix.size()}, aux{circle.data(), circle.size()};
    const double T[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    CranioError err{};
    ASSERT_EQ(ex.executor()->load(ex.get(), &main_path, &aux, T, "{}", 2, &err), CRANIO_OK)
        << err.message;
    CranioPerceptionOutput po{};
    po.struct_size = sizeof po;
    po.state = CRANIO_STATE_CANCELLOUS;
    CranioExecutorInput in{};
    in.struct_size = v14 ? sizeof in : offsetof(CranioExecutorInput, ring_amplitude);
    in.dt_s = 0.01;
    in.T_base_tcp = {{5, 0, 5}, {1, 0, 0, 0}};  // 5 mm above T_main's start: air
    in.perception = &po;
    in.sensed = 1;
    in.ring_sensed = 1;
    CranioExecutorOutput out{};
    out.struct_size = sizeof out;
    bool refused = false, latched = false;
    for (int k = 0; k < 200000 && !latched && !refused; ++k) {
      const bool air = in.T_base_tcp.position_mm[2] > 0;
      const double spindle = 0.02 + 0.012 * (air ? 0.0 : 4.0);  // the harmonics fall as 1/k
      in.force_n = air ? 0.3 : 4.0;
      in.sound_rms = air ? 0.03 : 0.2;
      in.ring_amplitude = spindle / 4;  // no ring: 3 mm and more of bone under the tip
      in.ring_reference_amplitude = spindle / 3;
      if (out.progress >= 0.7) po.state = CRANIO_STATE_BREAKTHROUGH;
      ASSERT_EQ(ex.executor()->step(ex.get(), &in, &out, &err), CRANIO_OK) << err.message;
      refused = out.rearm_perception != 0;
      latched = out.breakthrough != 0;
      in.T_base_tcp = out.T_base_tcp_target;  // ideal tracking
    }
    EXPECT_EQ(refused, v14) << (v14 ? "1.4" : "1.3");
    EXPECT_EQ(latched, !v14) << (v14 ? "1.4" : "1.3");
  }
}

}  // namespace
}  // namespace cranio::session
