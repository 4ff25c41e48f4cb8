// Perception in the control cycle: one full step (features from 10 force samples and 441
// audio samples, the CMA-TCN-Transformer, Algorithm 1) on one core, with p50/p99/max over
// many cycles, against the same network run by libtorch on the chunk each cycle (what a
// team would otherwise deploy). Target: p99 ≤ 0.5 ms. Run: build/bench/perception_bench
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "perception/abf.h"
#include "perception/cma_engine.h"
#include "perception/features.h"
#include "perception/tone_meter.h"
#include "perception/train/trainer.h"

namespace {

using namespace cranio::perception;

struct Setup {
  FeatureConfig features;
  NetConfig net;
  train::CmaNet torch_net{nullptr};
  ModelFile model;
  Setup() {
    torch::manual_seed(1);
    torch_net =
        train::CmaNet(net, features.force_dim(), features.sound_dim(), features.prior_dim());
    torch_net->eval();
    model.meta = {{"kind", "cma"},
                  {"net", net.to_json()},
                  {"features", features.to_json()},
                  {"normalization",
                   {{"mean", std::vector<float>(size_t(features.frame_dim()), 0.0f)},
                    {"std", std::vector<float>(size_t(features.frame_dim()), 1.0f)}}}};
    train::export_tensors(torch_net, &model);
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

void report(benchmark::State& state, std::vector<double>& us) {
  std::sort(us.begin(), us.end());
  auto q = [&](double p) { return us[std::min(us.size() - 1, size_t(p * double(us.size())))]; };
  state.counters["p50_us"] = q(0.50);
  state.counters["p99_us"] = q(0.99);
  state.counters["max_us"] = us.back();
}

void BM_PluginStep_FeaturesCmaAbf(benchmark::State& state) {
  auto& s = setup();
  StreamingFeatures features(s.features);
  CmaEngine engine(s.model);
  AdaptiveBayesianFilter abf;
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> wrench(60);
  std::vector<float> audio(441), frame(size_t(s.features.frame_dim()));
  for (auto& w : wrench) w = n(rng);
  for (auto& a : audio) a = static_cast<float>(0.1 * n(rng));
  CycleSamples cs;
  cs.wrench = wrench.data();
  cs.wrench_count = 10;
  cs.audio = audio.data();
  cs.audio_count = audio.size();
  std::vector<double> us;
  Belief o;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    features.push(cs, frame.data());
    engine.step(frame.data(), o.data());
    benchmark::DoNotOptimize(abf.step(o));
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    if (abf.locked()) abf.reset();
  }
  report(state, us);
}
BENCHMARK(BM_PluginStep_FeaturesCmaAbf)->Iterations(20000)->Unit(benchmark::kMicrosecond);

void BM_Baseline_LibtorchOnTheChunk(benchmark::State& state) {
  auto& s = setup();
  torch::set_num_threads(1);
  torch::InferenceMode guard;
  const auto& f = s.features;
  auto x = torch::randn({1, s.net.chunk(), f.frame_dim()});
  std::vector<double> us;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto logits =
        s.torch_net(x.narrow(2, 0, f.force_dim()), x.narrow(2, f.force_dim(), f.sound_dim()),
                    x.narrow(2, f.force_dim() + f.sound_dim(), f.prior_dim()));
    benchmark::DoNotOptimize(torch::softmax(logits, 1).data_ptr<float>());
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  report(state, us);
}
BENCHMARK(BM_Baseline_LibtorchOnTheChunk)->Iterations(3000)->Unit(benchmark::kMicrosecond);

void BM_AbfStep(benchmark::State& state) {
  AdaptiveBayesianFilter abf;
  const Belief o = {0.1, 0.2, 0.4, 0.2, 0.1};
  for (auto _ : state) {
    benchmark::DoNotOptimize(abf.step(o));
    if (abf.locked()) abf.reset();
  }
}
BENCHMARK(BM_AbfStep);

}  // namespace

// The thin-plate ring's pair each cycle (the executor's completion by the ring and its hold):
// two Hann-windowed Goertzel bins over the cycle's 441 samples, against what one would
// otherwise write — FFTW's r2c of the windowed cycle (plan made once), reading the nearest bins
// (100 Hz apart at 441 samples, so 2667 Hz falls between two: less exact as well).
std::vector<float> cycle_audio() {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 0.004);
  std::vector<float> s(441);
  for (size_t i = 0; i < s.size(); ++i) {
    const double t = double(i) / 44100;
    s[i] = float(0.006 * std::sin(2 * M_PI * 2000 * t) + 0.03 * std::sin(2 * M_PI * 2666.7 * t) +
                 g(rng));
  }
  return s;
}

void BM_RingTones_Goertzel(benchmark::State& state) {
  const auto s = cycle_audio();
  for (auto _ : state) {
    const RingTones t = ring_tones(s.data(), s.size(), 44100, 40000, 4);
    benchmark::DoNotOptimize(t);
  }
}
BENCHMARK(BM_RingTones_Goertzel);

void BM_Baseline_RingTonesFftw(benchmark::State& state) {
  const auto s = cycle_audio();
  const int n = int(s.size());
  std::vector<double> in(static_cast<size_t>(n)), window(static_cast<size_t>(n));
  std::vector<fftw_complex> out(static_cast<size_t>(n / 2 + 1));
  for (int i = 0; i < n; ++i) window[size_t(i)] = 0.5 - 0.5 * std::cos(2 * M_PI * i / (n - 1));
  fftw_plan plan = fftw_plan_dft_r2c_1d(n, in.data(), out.data(), FFTW_ESTIMATE);
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) in[size_t(i)] = window[size_t(i)] * s[size_t(i)];
    fftw_execute(plan);
    const auto bin = [&](double hz) {
      const auto& c = out[size_t(std::lround(hz * n / 44100))];
      return std::hypot(c[0], c[1]);
    };
    benchmark::DoNotOptimize(bin(2666.7));
    benchmark::DoNotOptimize(bin(2000.0));
  }
  fftw_destroy_plan(plan);
}
BENCHMARK(BM_Baseline_RingTonesFftw);

BENCHMARK_MAIN();
