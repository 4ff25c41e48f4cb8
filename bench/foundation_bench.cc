// Foundation costs: crossing the plugin ABI (vs a direct call), token authentication, and a
// durable blob write (vs a plain ofstream write without fsync, what one would write by hand).
// Run: build/bench/foundation_bench   (figures in docs/BENCHMARKS.md)
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <fstream>

#include "auth/token_store.h"
#include "plugin_host/plugin_host.h"
#include "storage/blob_store.h"
#include "storage/database.h"
#include "util/hash.h"

namespace {

namespace fs = std::filesystem;
using namespace cranio;

fs::path scratch(const std::string& name) {
  auto p = fs::temp_directory_path() / ("cranio-bench-" + name + "-" + random_hex(4));
  fs::create_directories(p);
  return p;
}

// The same work the fixture's plan does on an empty mesh, compiled into this binary.
__attribute__((noinline)) CranioStatus direct_plan(void*, const CranioMesh* mesh, const char*,
                                                   size_t, CranioBuffer*, CranioError* err) {
  if (!mesh || mesh->triangle_count == 0) {
    std::snprintf(err->message, sizeof err->message, "%s", "mesh has no triangles");
    return CRANIO_ERROR_INVALID_ARGUMENT;
  }
  return CRANIO_OK;
}

void BM_DirectCall(benchmark::State& state) {
  CranioMesh mesh{nullptr, 0, nullptr, 0};
  CranioError err{};
  for (auto _ : state) benchmark::DoNotOptimize(direct_plan(nullptr, &mesh, "", 0, nullptr, &err));
}
BENCHMARK(BM_DirectCall);

void BM_PluginCall(benchmark::State& state) {
  plugins::PluginHost host(fs::temp_directory_path());
  if (!host.load_file(std::string(CRANIO_FIXTURE_DIR) + "/good.so")) {
    state.SkipWithError("fixture good.so not built");
    return;
  }
  plugins::PluginInstance instance(host.loaded()[0], "{}");
  const auto* api = instance.planner();
  CranioMesh mesh{nullptr, 0, nullptr, 0};
  CranioError err{};
  for (auto _ : state)
    benchmark::DoNotOptimize(api->plan(instance.get(), &mesh, "", 0, nullptr, &err));
}
BENCHMARK(BM_PluginCall);

void BM_TokenAuthenticate(benchmark::State& state) {
  const auto dir = scratch("auth");
  storage::Database db(dir / "cranio.db");
  auth::TokenStore tokens(db);
  for (int i = 0; i < 1000; ++i) {
    std::string name = "t";  // (not "t" + …: GCC 12 -Wrestrict false positive)
    name += std::to_string(i);
    tokens.create(name, auth::Role::kViewer, {});
  }
  const auto secret = tokens.create("me", auth::Role::kOperator, {}).secret;
  for (auto _ : state) benchmark::DoNotOptimize(tokens.authenticate(secret));
  fs::remove_all(dir);
}
BENCHMARK(BM_TokenAuthenticate);

void BM_BlobPutDurable(benchmark::State& state) {
  const auto dir = scratch("blob");
  storage::BlobStore blobs(dir);
  std::string bytes(static_cast<size_t>(state.range(0)), 'b');
  uint64_t i = 0;
  for (auto _ : state) {
    std::memcpy(bytes.data(), &i, sizeof i);  // new content each time
    ++i;
    benchmark::DoNotOptimize(blobs.put(bytes));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * state.range(0));
  fs::remove_all(dir);
}
BENCHMARK(BM_BlobPutDurable)->Arg(64 << 10)->Arg(4 << 20)->Unit(benchmark::kMillisecond);

// Baseline: what a hand-written save would do (no hash, no fsync, no atomic rename).
void BM_OfstreamWriteBaseline(benchmark::State& state) {
  const auto dir = scratch("ofstream");
  std::string bytes(static_cast<size_t>(state.range(0)), 'b');
  uint64_t i = 0;
  for (auto _ : state) {
    std::ofstream out(dir / std::to_string(i++), std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * state.range(0));
  fs::remove_all(dir);
}
BENCHMARK(BM_OfstreamWriteBaseline)->Arg(64 << 10)->Arg(4 << 20)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
