// The recording format: bit-exact round trips and clear errors for damaged files.
#include "recording/recording.h"
#include "recording/sensor_source.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "test_dir.h"

namespace cranio::recording {
namespace {

std::string bytes_of(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Recording sample(uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 3);
  Recording r;
  r.metadata = {
      {"force_rate_hz", 1000}, {"audio_rate_hz", 44100}, {"source", "test"}, {"seed", seed}};
  for (int i = 0; i < 1500; ++i) {
    r.wrench.push_back({g(rng), g(rng), g(rng), g(rng), g(rng), g(rng)});
    r.labels.push_back(static_cast<uint8_t>(i * 5 / 1500));
  }
  for (int i = 0; i < 66150; ++i)
    r.audio.push_back(static_cast<float>(std::sin(i * 0.01) * 0.5 + 1e-3 * g(rng)));
  for (int i = 0; i < 150; ++i) {
    CycleRecord c;
    c.time_s = i * 0.01;
    c.tcp_measured = {g(rng), g(rng), g(rng), 1, 0, 0, 0};
    c.tcp_commanded = {g(rng), g(rng), g(rng), 0, 1, 0, 0};
    c.feed_mm_s = 2;
    c.progress = i / 150.0;
    c.joints_rad = {0.1, 0.2, 0.3, -1, 0, 1, 0};
    c.phase = 1;
    c.state = i % 5;
    r.cycles.push_back(c);
  }
  r.events.push_back({1.234, "breakthrough", {{"depth_mm", 6.1}}});
  r.events.push_back({1.3, "trip", {{"reason", "force limit"}}});
  return r;
}

TEST(Recording, RoundTripsExactly) {
  testing::TempDir dir;
  const Recording r = sample(1);
  write(dir.path() / "a.crec", r);
  const Recording back = read(dir.path() / "a.crec");
  EXPECT_EQ(back.metadata, r.metadata);
  EXPECT_EQ(back.wrench, r.wrench);
  EXPECT_EQ(back.labels, r.labels);
  EXPECT_EQ(back.audio, r.audio);
  EXPECT_EQ(back.cycles, r.cycles);
  EXPECT_EQ(back.events, r.events);
  write(dir.path() / "b.crec", back);
  EXPECT_EQ(bytes_of(dir.path() / "a.crec"), bytes_of(dir.path() / "b.crec")) << "not bit-exact";
}

TEST(Recording, StreamingWriterMatchesTheWholeWriterBlockForBlockContent) {
  testing::TempDir dir;
  const Recording r = sample(2);
  {
    Writer w(dir.path() / "s.crec", r.metadata);
    for (size_t i = 0; i < r.wrench.size(); i += 10) w.wrench(&r.wrench[i], 10, &r.labels[i]);
    for (size_t i = 0; i < r.audio.size(); i += 441) w.audio(&r.audio[i], 441);
    for (const auto& c : r.cycles) w.cycle(c);
    for (const auto& e : r.events) w.event(e);
  }  // the destructor finishes
  const Recording back = read(dir.path() / "s.crec");
  EXPECT_EQ(back.wrench, r.wrench);
  EXPECT_EQ(back.audio, r.audio);
  EXPECT_EQ(back.cycles.size(), r.cycles.size());
}

TEST(Recording, DamagedFilesAreClearErrors) {
  testing::TempDir dir;
  write(dir.path() / "ok.crec", sample(3));
  const std::string ok = bytes_of(dir.path() / "ok.crec");
  auto expect_error = [&](const std::string& bytes, const std::string& needle) {
    std::ofstream(dir.path() / "bad.crec", std::ios::binary) << bytes;
    try {
      read(dir.path() / "bad.crec");
      ADD_FAILURE() << "accepted a damaged file (" << needle << ")";
    } catch (const RecordingError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("NOTARECORDINGATALL", "bad magic");
  expect_error(ok.substr(0, ok.size() - 40), "truncated");
  expect_error(ok.substr(0, ok.size() - 48), "no end block");
  std::string newer = ok;
  newer[8] = 9;  // version
  expect_error(newer, "version 9");
  EXPECT_THROW(Writer(dir.path() / "x.crec", {{"force_rate_hz", 1000}}), RecordingError);
}

}  // namespace
}  // namespace cranio::recording

namespace cranio::recording {
namespace {

// A recording played back as a live sensor: every sample once, in order, cycle by cycle
// (10 F/T samples and 441 audio samples per 10 ms at 1 kHz / 44.1 kHz), then from the start.
TEST(SensorReplay, PlaysARecordingBackCycleByCycleAndLoops) {
  testing::TempDir dir;
  Recording r;
  r.metadata = {{"force_rate_hz", 1000}, {"audio_rate_hz", 44100}};
  for (int i = 0; i < 50; ++i)
    r.wrench.push_back({double(i), 0, 0, 0, 0, 0}), r.labels.push_back(0);
  for (int i = 0; i < 2205; ++i) r.audio.push_back(float(i));
  write(dir.path() / "r.crec", r);
  ReplaySensorSource src(dir.path() / "r.crec", true);
  EXPECT_EQ(src.wrench_rate_hz(), 1000);
  double w[6 * 32];
  float a[1024];
  size_t nw = 0, na = 0;
  for (int cycle = 0; cycle < 5; ++cycle) {
    src.next_cycle(w, 32, &nw, a, 1024, &na);
    ASSERT_EQ(nw, 10u);
    ASSERT_EQ(na, 441u);
    EXPECT_EQ(w[0], 10.0 * cycle);
    EXPECT_EQ(a[0], 441.0f * float(cycle));
  }
  src.next_cycle(w, 32, &nw, a, 1024, &na);  // looped
  EXPECT_EQ(w[0], 0.0);
  EXPECT_THROW(ReplaySensorSource(dir.path() / "missing.crec", false), RecordingError);
}

}  // namespace
}  // namespace cranio::recording
