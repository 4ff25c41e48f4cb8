// Simulator speed: how many times faster than real time one core simulates the rib plate
// trial (force 1 kHz, sound 44.1 kHz, dexel removal), against the target of 20×.
// Run: build/bench/sim_bench   (figures: docs/BENCHMARKS.md)
#include <benchmark/benchmark.h>

#include "simulation/plate_trial.h"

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

}  // namespace

BENCHMARK_MAIN();
