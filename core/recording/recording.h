// Recordings: one file per run holding force, audio, per-cycle robot state and commands,
// per-sample truth labels, events and metadata. The simulator writes them, a real DAQ session
// writes the same, perception trains on them. Layout: docs/recording-format.md.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace cranio::recording {

constexpr char kMagic[8] = {'C', 'R', 'A', 'N', 'I', 'O', 'R', 'C'};
constexpr uint32_t kFormatVersion = 1;

class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One control cycle (100 Hz): measured and commanded TCP, feed, progress, joints.
struct CycleRecord {
  double time_s = 0;
  std::array<double, 7> tcp_measured{};   // x y z mm, qw qx qy qz
  std::array<double, 7> tcp_commanded{};  // same
  double feed_mm_s = 0;
  double progress = 0;  // ξ
  std::array<double, 7> joints_rad{};
  int32_t phase = 0;  // executor phase
  int32_t state = 0;  // perception state (−1 if none)
  bool operator==(const CycleRecord&) const = default;
};

struct Event {
  double time_s = 0;
  std::string type;  // "breakthrough", "trip", …
  nlohmann::json details = nlohmann::json::object();
  bool operator==(const Event&) const = default;
};

// Everything in one recording, in memory.
struct Recording {
  nlohmann::json metadata = nlohmann::json::object();  // must hold force_rate_hz, audio_rate_hz
  std::vector<std::array<double, 6>> wrench;           // Fx Fy Fz N, Tx Ty Tz N·mm; tcp frame
  std::vector<float> audio;                            // mono, ±1 full scale
  std::vector<uint8_t> labels;  // one per wrench sample: 0 air … 4 breakthrough
  std::vector<CycleRecord> cycles;
  std::vector<Event> events;
};

// Streams a recording to disk block by block, so a long live session never holds it all.
class Writer {
 public:
  // Truncates `file`; metadata must contain numbers force_rate_hz and audio_rate_hz.
  Writer(const std::filesystem::path& file, const nlohmann::json& metadata);
  ~Writer();  // finishes if finish() was not called
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  void wrench(const std::array<double, 6>* samples, size_t count, const uint8_t* labels);
  void audio(const float* samples, size_t count);
  void cycle(const CycleRecord& record);
  void event(const Event& e);
  // Writes the end block (counts), flushes and closes. Throws RecordingError on I/O failure.
  void finish();

 private:
  void block(uint32_t type, const void* payload, uint64_t size);
  std::ofstream out_;
  std::filesystem::path file_;
  uint64_t wrench_count_ = 0, audio_count_ = 0, cycle_count_ = 0, event_count_ = 0;
  bool finished_ = false;
};

void write(const std::filesystem::path& file, const Recording& recording);
// Throws RecordingError naming what is wrong (magic, version, truncation, a bad block).
Recording read(const std::filesystem::path& file);

}  // namespace cranio::recording
