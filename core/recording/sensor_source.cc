#include "recording/sensor_source.h"

#include <cmath>

namespace cranio::recording {

ReplaySensorSource::ReplaySensorSource(const std::filesystem::path& file, bool loop)
    : rec_(read(file)),
      wrench_hz_(rec_.metadata.value("force_rate_hz", 0.0)),
      audio_hz_(rec_.metadata.value("audio_rate_hz", 0.0)),
      loop_(loop) {
  if (!(wrench_hz_ > 0) || !(audio_hz_ > 0))
    throw RecordingError(file.string() + ": metadata lacks force_rate_hz / audio_rate_hz");
  if (rec_.wrench.empty()) throw RecordingError(file.string() + ": no force samples to replay");
}

void ReplaySensorSource::next_cycle(double* wrench6, size_t wrench_capacity, size_t* wrench_count,
                                    float* audio, size_t audio_capacity, size_t* audio_count) {
  // Sample ranges by the cycle's time span, so non-integer samples per cycle add up exactly.
  auto span = [&](double rate, size_t total, size_t* from, size_t* to) {
    const uint64_t cycles = static_cast<uint64_t>(double(total) / rate * 100);
    uint64_t k = cycle_;
    if (loop_ && cycles > 0) k %= cycles;
    *from = std::min(total, size_t(std::llround(double(k) * rate / 100)));
    *to = std::min(total, size_t(std::llround(double(k + 1) * rate / 100)));
  };
  size_t a, b;
  span(wrench_hz_, rec_.wrench.size(), &a, &b);
  *wrench_count = std::min(b - a, wrench_capacity);
  for (size_t i = 0; i < *wrench_count; ++i)
    for (size_t k = 0; k < 6; ++k) wrench6[6 * i + k] = rec_.wrench[a + i][k];
  span(audio_hz_, rec_.audio.size(), &a, &b);
  *audio_count = std::min(b - a, audio_capacity);
  for (size_t i = 0; i < *audio_count; ++i) audio[i] = rec_.audio[a + i];
  ++cycle_;
}

}  // namespace cranio::recording
