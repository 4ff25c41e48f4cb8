// The perception plugins ("cma", "force-threshold") through the real host and C ABI, fed a
// simulated plate trial cycle by cycle: the shipped model finds the breakthrough after it
// happens and not before, step() allocates nothing after warm-up, and bad models and bad
// frames get clear errors without breaking the instance.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <fstream>

#include "perception/model_file.h"
#include "plugin_host/plugin_host.h"
#include "simulation/plate_trial.h"

// Counts every allocation in the process while `g_counting` is set; the plugin's calls bind
// to these (the executable's symbols come first), then go to glibc's allocator.
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
}
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void count() {
  if (g_counting.load(std::memory_order_relaxed))
    g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace
extern "C" {
void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t s) {
  count();
  return __libc_calloc(n, s);
}
void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}
int posix_memalign(void** out, size_t align, size_t n) {
  count();
  *out = __libc_memalign(align, n);
  return *out ? 0 : 12;  // ENOMEM
}
void* aligned_alloc(size_t align, size_t n) {
  count();
  return __libc_memalign(align, n);
}
void* memalign(size_t align, size_t n) {
  count();
  return __libc_memalign(align, n);
}
}

namespace cranio::plugins {
namespace {

class PerceptionPlugin : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    simulation::PlateTrialParams p;
    p.seed = 424242;  // not a training or evaluation seed
    rec_ = simulation::simulate_plate_trial(p, &truth_);
  }
  void SetUp() override {
    host_ = std::make_unique<PluginHost>(std::filesystem::temp_directory_path());
    ASSERT_TRUE(host_->load_file(std::string(CRANIO_PLUGIN_DIR) + "/perception_cma.so"));
    ASSERT_TRUE(host_->load_file(std::string(CRANIO_PLUGIN_DIR) + "/perception_threshold.so"));
  }
  const LoadedPlugin& plugin(const std::string& name) const {
    for (const auto& p : host_->loaded())
      if (p.name == name) return p;
    throw std::runtime_error("plugin not loaded: " + name);
  }
  // The cycle-k frame of the recording, as the host builds it from hardware feedback.
  CranioSensorFrame frame(size_t k) {
    CranioSensorFrame f{};
    f.struct_size = sizeof f;
    f.time_s = rec_.cycles[k].time_s;
    f.wrench = rec_.wrench[k * 10].data();
    f.wrench_count = 10;
    f.wrench_rate_hz = 1000;
    const size_t a0 = static_cast<size_t>(std::llround(k * 441.0)),
                 a1 = static_cast<size_t>(std::llround((k + 1) * 441.0));
    f.audio = rec_.audio.data() + a0;
    f.audio_count = std::min(rec_.audio.size(), a1) - a0;
    f.audio_rate_hz = 44100;
    f.progress = rec_.cycles[k].progress;
    const auto& m = rec_.cycles[k].tcp_measured;
    f.T_base_tcp = {{m[0], m[1], m[2]}, {m[3], m[4], m[5], m[6]}};
    return f;
  }
  // Runs the whole trial; returns the first cycle reporting breakthrough (or −1).
  long run(PluginInstance& inst, long* allocations_after_warmup) {
    const auto* api = inst.perception();
    CranioError err{};
    EXPECT_EQ(api->reset(inst.get(), &err), CRANIO_OK) << err.message;
    long first = -1;
    for (size_t k = 0; k < rec_.cycles.size(); ++k) {
      CranioSensorFrame f = frame(k);
      CranioPerceptionOutput out{};
      out.struct_size = sizeof out;
      if (k == 10) g_counting = true;  // warm-up: the first cycles may touch lazy state
      const CranioStatus s = api->step(inst.get(), &f, &out, &err);
      EXPECT_EQ(s, CRANIO_OK) << err.message;
      double sum = 0;
      for (double x : out.raw_posterior) sum += x;
      EXPECT_NEAR(sum, 1.0, 1e-9);
      if (first < 0 && out.state == CRANIO_STATE_BREAKTHROUGH) first = static_cast<long>(k);
      if (first >= 0) {
        EXPECT_EQ(out.locked, 1);
      }
    }
    g_counting = false;
    *allocations_after_warmup = g_allocations.exchange(0);
    return first;
  }
  std::unique_ptr<PluginHost> host_;
  static inline recording::Recording rec_;
  static inline simulation::PlateTruth truth_;
};

TEST_F(PerceptionPlugin, CmaFindsTheBreakthroughAfterItHappensWithoutAllocating) {
  PluginInstance cma(plugin("cma"), "");
  long allocations = -1;
  const long first = run(cma, &allocations);
  ASSERT_GE(first, 0) << "never reported breakthrough";
  const double decided_s = (first + 1) * 0.01;
  EXPECT_GE(decided_s, truth_.breakthrough_time_s) << "premature breakthrough";
  EXPECT_LT(decided_s - truth_.breakthrough_time_s, 0.2) << "breakthrough found too late";
  EXPECT_EQ(allocations, 0) << "heap allocations in step() after warm-up";
  // reset() starts a new run: the same trial gives the same answer.
  EXPECT_EQ(run(cma, &allocations), first);
}

// ABI 1.2: the executor refuses a lock its gate finds too early and asks for a re-arm; the
// lock is released, the filter cannot lock again on the very next cycle (it restarts above the
// inner table), and the network's context is kept: the breakthrough is found again.
TEST_F(PerceptionPlugin, RearmReleasesTheLockWithoutAllocatingAndTheBreakthroughIsFoundAgain) {
  PluginInstance cma(plugin("cma"), "");
  const auto* api = cma.perception();
  ASSERT_GE(api->struct_size, offsetof(CranioPerceptionApi, rearm) + sizeof api->rearm);
  ASSERT_NE(api->rearm, nullptr);
  CranioError err{};
  ASSERT_EQ(api->reset(cma.get(), &err), CRANIO_OK);
  long first = -1, again = -1;
  bool released = false;
  for (size_t k = 0; k < rec_.cycles.size() && again < 0; ++k) {
    CranioSensorFrame f = frame(k);
    CranioPerceptionOutput out{};
    out.struct_size = sizeof out;
    ASSERT_EQ(api->step(cma.get(), &f, &out, &err), CRANIO_OK) << err.message;
    if (first >= 0 && !released) {
      released = true;
      EXPECT_EQ(out.locked, 0) << "the lock survived rearm";
      EXPECT_NE(out.state, CRANIO_STATE_BREAKTHROUGH);
    } else if (first >= 0 && out.locked) {
      again = long(k);
    }
    if (first < 0 && out.locked) {
      first = long(k);
      g_counting = true;
      ASSERT_EQ(api->rearm(cma.get(), &err), CRANIO_OK) << err.message;
      g_counting = false;
      EXPECT_EQ(g_allocations.exchange(0), 0) << "rearm allocated";
    }
  }
  ASSERT_GE(first, 0);
  EXPECT_GT(again, first + 1) << "the breakthrough was not found again after rearm";
  EXPECT_LT((again - first) * 0.01, 1.0)
      << "found again only " << (again - first) * 0.01 << " s later";

  // The force-drop detector could not see its drop again after a release: it has no rearm and
  // keeps its lock (the executor then takes it when the gate opens, as in ABI 1.1).
  PluginInstance threshold(plugin("force-threshold"), "");
  EXPECT_EQ(threshold.perception()->rearm, nullptr);
}

TEST_F(PerceptionPlugin, TheAllocationCounterCounts) {
  g_allocations = 0;
  g_counting = true;
  auto* v = new std::vector<int>(100);
  g_counting = false;
  delete v;
  EXPECT_GE(g_allocations.exchange(0), 2);  // the vector and its buffer
}

TEST_F(PerceptionPlugin, ThresholdBaselineRunsWithoutAllocating) {
  PluginInstance baseline(plugin("force-threshold"), "");
  long allocations = -1;
  run(baseline, &allocations);
  EXPECT_EQ(allocations, 0);
}

TEST_F(PerceptionPlugin, RefusesAModelThatDoesNotFitTheSensors) {
  auto model = perception::read_model(CRANIO_MODEL_DIR "/cma-fused.cpm");
  model.meta["features"]["audio_rate_hz"] = 48000;
  const auto path = std::filesystem::temp_directory_path() / "cranio-mismatched.cpm";
  perception::write_model(path, model);
  try {
    PluginInstance bad(plugin("cma"), nlohmann::json{{"model", path.string()}}.dump());
    FAIL() << "accepted a model for 48 kHz audio";
  } catch (const PluginError& e) {
    EXPECT_NE(std::string(e.what()).find("audio_rate_hz"), std::string::npos) << e.what();
  }
  // …unless the sensors really deliver 48 kHz.
  EXPECT_NO_THROW(PluginInstance(
      plugin("cma"),
      nlohmann::json{{"model", path.string()}, {"features", {{"audio_rate_hz", 48000}}}}.dump()));
  std::filesystem::remove(path);
  for (const char* config :
       {R"({"model": "/nonexistent.cpm"})", R"({"colour": "red"})", R"({"abf": {"tau": 7}})",
        R"({"model": ")" CRANIO_MODEL_DIR R"(/force-threshold.cpm"})"}) {
    try {
      PluginInstance bad(plugin("cma"), config);
      ADD_FAILURE() << "accepted " << config;
    } catch (const PluginError& e) {
      EXPECT_GT(std::string(e.what()).size(), 10u) << config;
    }
  }
}

TEST_F(PerceptionPlugin, BadFramesGetAClearErrorAndTheInstanceCarriesOn) {
  PluginInstance cma(plugin("cma"), "");
  const auto* api = cma.perception();
  CranioError err{};
  CranioPerceptionOutput out{};
  out.struct_size = sizeof out;
  EXPECT_EQ(api->step(cma.get(), nullptr, &out, &err), CRANIO_ERROR_INVALID_ARGUMENT);
  CranioSensorFrame f = frame(0);
  f.audio_rate_hz = 48000;
  EXPECT_EQ(api->step(cma.get(), &f, &out, &err), CRANIO_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(err.message).find("audio_rate_hz"), std::string::npos) << err.message;
  std::vector<double> w(rec_.wrench[0].begin(), rec_.wrench[0].end());
  w.resize(60, 0.0);
  w[1] = std::nan("");
  f = frame(0);
  f.wrench = w.data();
  EXPECT_EQ(api->step(cma.get(), &f, &out, &err), CRANIO_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(err.message).find("finite"), std::string::npos) << err.message;
  f = frame(0);
  EXPECT_EQ(api->step(cma.get(), &f, &out, &err), CRANIO_OK) << err.message;
  EXPECT_EQ(out.state, CRANIO_STATE_AIR);
}

}  // namespace
}  // namespace cranio::plugins
