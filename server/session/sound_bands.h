// The live view's sound features: the level of one control cycle's audio in 8 log-spaced
// bands (100 Hz – 20 kHz), Hann-windowed FFT. A display aid, not the network's input (the
// perception plugin computes its own features).
#pragma once

#include <fftw3.h>

#include <array>
#include <vector>

namespace cranio::session {

class SoundBands {
 public:
  static constexpr int kBands = 8;
  SoundBands();
  ~SoundBands();
  SoundBands(const SoundBands&) = delete;
  SoundBands& operator=(const SoundBands&) = delete;
  // dB re full scale per band; −120 for silence.
  std::array<double, kBands> compute(const float* samples, size_t count, double rate_hz);

 private:
  static constexpr int kN = 1024;
  std::vector<double> in_;
  fftw_complex* out_;
  fftw_plan plan_;
};

}  // namespace cranio::session
