// Control-loop timing at 100 Hz in real time: the full loop (sim hardware with the milling
// simulator, cma perception, projection executor, monitors, telemetry ring) against the
// floor of an empty sleep_until loop on the same machine in the same run. Reports cycle-start
// lateness p99 and max. Run: build/bench/control_loop_bench   (figures: docs/BENCHMARKS.md)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "phantom/phantom_skull.h"
#include "planning/plan_abi.h"
#include "planning/planner.h"
#include "session/control_loop.h"

namespace {

using namespace cranio;

void BM_EmptyLoopFloor(benchmark::State& state) {
  using clock = std::chrono::steady_clock;
  std::vector<double> late;
  for (auto _ : state) {
    auto next = clock::now();
    for (int k = 0; k < 1000; ++k) {
      next += std::chrono::milliseconds(10);
      std::this_thread::sleep_until(next);
      late.push_back(std::chrono::duration<double, std::milli>(clock::now() - next).count());
    }
  }
  std::sort(late.begin(), late.end());
  state.counters["lateness_p99_ms"] = late[late.size() * 99 / 100];
  state.counters["lateness_max_ms"] = late.back();
}
BENCHMARK(BM_EmptyLoopFloor)->Iterations(1)->Unit(benchmark::kSecond);

void BM_ControlLoopRealtime(benchmark::State& state) {
  plugins::PluginHost host(std::filesystem::temp_directory_path());
  for (const char* so : {"hardware_sim.so", "perception_cma.so", "executor_projection.so"})
    host.load_file(std::string(CRANIO_PLUGIN_DIR) + "/" + so);
  const phantom::PhantomSkull skull{phantom::PhantomParams{}};
  planning::PlanRequest req;
  req.center_mm = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
  req.radius_mm = 3;
  req.depth_per_turn_mm = 1.5;
  const auto plan = planning::plan(skull.mesh(), req);
  const auto main = planning::to_abi(plan.main_path), aux = planning::to_abi(plan.aux_path);
  for (auto _ : state) {
    plugins::PluginInstance sim(*host.find("sim"),
                                R"({"seed": 2, "window": {"half_width_mm": 6, "radius_mm": 3}})");
    plugins::PluginInstance cma(*host.find("cma"), "");
    plugins::PluginInstance ex(*host.find("projection"), "");
    CranioError err{};
    sim.hardware()->start(sim.get(), &err);
    const CranioTrajectory tm{main.data(), main.size()}, ta{aux.data(), aux.size()};
    const double T[16] = {1, 0, 0, 550, 0, 1, 0, 0, 0, 0, 1, 150, 0, 0, 0, 1};
    const std::string params = R"({"v_set_mm_s": 4, "v_safe_mm_s": 2})";
    ex.executor()->load(ex.get(), &tm, &ta, T, params.data(), params.size(), &err);
    session::ControlLoop loop(sim, &cma, ex, {}, {});
    loop.start();
    session::TelemetryFrame f;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < end && loop.state() == session::LoopState::kRunning) {
      while (loop.pop(&f)) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a consumer at 50 Hz
    }
    loop.abort();
    loop.join();
    const auto s = loop.stats();
    state.counters["cycles"] = static_cast<double>(s.cycles);
    state.counters["lateness_p99_ms"] = s.lateness_p99_ms;
    state.counters["lateness_max_ms"] = s.lateness_max_ms;
    state.counters["dropped_frames"] = static_cast<double>(s.dropped_frames);
  }
}
BENCHMARK(BM_ControlLoopRealtime)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
