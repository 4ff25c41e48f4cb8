// Simulator speed: how many times faster than real time one core simulates (1) the rib plate
// trial and (2) an open-loop spiral craniotomy of R = 10 mm on the phantom (the whole cell:
// IK, servo, compliance, dexel removal, F/T, 44.1 kHz sound, the recording in memory) —
// each on today's path and on the reference path (SimCellParams::reference_path, the code
// before the 2026-12-18 speed-up) in the same run. Targets: plate ≥ 20×, spiral ≥ 60× (#13).
// Run: build/bench/sim_bench   (figures: docs/BENCHMARKS.md)
#include <benchmark/benchmark.h>

#include "simulation/plate_trial.h"
#include "simulation/spiral_trial.h"

namespace {

void BM_PlateTrial(benchmark::State& state) {
  double simulated_s = 0;
  uint64_t seed = 1;
  for (auto _ : state) {
    cranio::simulation::PlateTrialParams p;
    p.seed = seed++;
    p.feed_mm_s = 1.0;
    cranio::simulation::PlateTruth truth;
    benchmark::DoNotOptimize(cranio::simulation::simulate_plate_trial(p, &truth));
    simulated_s += truth.duration_s;
  }
  // Simulated seconds per wall second = the real-time factor.
  state.counters["realtime_factor"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PlateTrial)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// Arg 0: today's path; 1: the reference path. Seed 3 is the one docs/BENCHMARKS.md has used
// for cranio-sim spirals since 2026-12-13 (584 s simulated).
void BM_SpiralTrialR10(benchmark::State& state) {
  double simulated_s = 0;
  for (auto _ : state) {
    cranio::simulation::SpiralTrialParams p;
    p.seed = 3;
    p.radius_mm = 10;
    p.urdf = CRANIO_DEFAULT_URDF;
    p.reference_sim = state.range(0) == 1;
    cranio::simulation::SpiralTruth truth;
    benchmark::DoNotOptimize(cranio::simulation::simulate_spiral_trial(p, &truth));
    simulated_s += truth.duration_s;
  }
  state.counters["realtime_factor"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
  state.SetLabel(state.range(0) == 1 ? "reference path" : "today's path");
}
BENCHMARK(BM_SpiralTrialR10)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
