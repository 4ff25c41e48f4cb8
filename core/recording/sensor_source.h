// Where a real cell's F/T and microphone samples come from. The hardware plugin asks once per
// 10 ms control cycle for what arrived since the last call; an implementation must not block
// (a DAQ driver fills a lock-free buffer from its own thread and next_cycle drains it).
// ReplaySensorSource plays a recording's streams back cycle by cycle (at the recording's
// rates), so the perception pipeline runs the same on a bench without sensors.
#pragma once

#include <array>
#include <filesystem>
#include <memory>

#include "recording/recording.h"

namespace cranio::recording {

class SensorSource {
 public:
  virtual ~SensorSource() = default;
  virtual double wrench_rate_hz() const = 0;
  virtual double audio_rate_hz() const = 0;
  // Copies up to the capacities; returns the counts written. [control path]
  virtual void next_cycle(double* wrench6, size_t wrench_capacity, size_t* wrench_count,
                          float* audio, size_t audio_capacity, size_t* audio_count) = 0;
};

class ReplaySensorSource : public SensorSource {
 public:
  // Throws RecordingError naming what is wrong with the file. loop: start over at the end.
  ReplaySensorSource(const std::filesystem::path& file, bool loop);
  double wrench_rate_hz() const override { return wrench_hz_; }
  double audio_rate_hz() const override { return audio_hz_; }
  void next_cycle(double* wrench6, size_t wrench_capacity, size_t* wrench_count, float* audio,
                  size_t audio_capacity, size_t* audio_count) override;

 private:
  Recording rec_;
  double wrench_hz_, audio_hz_;
  bool loop_;
  uint64_t cycle_ = 0;
};

}  // namespace cranio::recording
