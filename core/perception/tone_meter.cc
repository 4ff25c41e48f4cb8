#include "perception/tone_meter.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace cranio::perception {

namespace {

// Goertzel's recurrence for each frequency over the Hann-windowed samples, in one pass (the
// Hann window: neighbouring spindle harmonics, ±f₀ ≥ 6 bins away in 10 ms, leak < 0.1 %); the
// window by a rotating phasor (a cos per sample made the pair 6× slower than FFTW's whole r2c,
// bench/perception_bench.cc). Amplitudes into amp[0, k).
template <size_t K>
void hann_goertzel(const float* samples, size_t n, double rate_hz,
                   const std::array<double, K>& frequency_hz, std::array<double, K>* amp) {
  amp->fill(0);
  if (n < 16) return;
  std::array<double, K> coeff{}, s1{}, s2{};
  std::array<bool, K> valid{};
  for (size_t k = 0; k < K; ++k) {
    valid[k] = frequency_hz[k] > 0 && frequency_hz[k] < rate_hz / 2;
    coeff[k] = 2 * std::cos(2 * M_PI * frequency_hz[k] / rate_hz);
  }
  const double step = 2 * M_PI / static_cast<double>(n - 1);
  const double cos_step = std::cos(step), sin_step = std::sin(step);
  double c = 1, s = 0, window_sum = 0;  // cos and sin of step·i
  for (size_t i = 0; i < n; ++i) {
    const double hann = 0.5 - 0.5 * c;
    window_sum += hann;
    const double x = hann * samples[i];
    for (size_t k = 0; k < K; ++k) {
      const double s0 = x + coeff[k] * s1[k] - s2[k];
      s2[k] = s1[k];
      s1[k] = s0;
    }
    const double c_next = c * cos_step - s * sin_step;
    s = s * cos_step + c * sin_step;
    c = c_next;
  }
  for (size_t k = 0; k < K; ++k) {
    const double power = s1[k] * s1[k] + s2[k] * s2[k] - coeff[k] * s1[k] * s2[k];
    (*amp)[k] = valid[k] ? 2 * std::sqrt(std::max(0.0, power)) / window_sum : 0.0;
  }
}

}  // namespace

double tone_amplitude(const float* samples, size_t n, double rate_hz, double frequency_hz) {
  std::array<double, 1> amp{};
  hann_goertzel<1>(samples, n, rate_hz, {frequency_hz}, &amp);
  return amp[0];
}

RingTones ring_tones(const float* samples, size_t n, double rate_hz, double spindle_rpm,
                     int resonance_harmonic) {
  const double f0_hz = spindle_rpm / 60.0;
  std::array<double, 2> amp{};
  hann_goertzel<2>(samples, n, rate_hz,
                   {resonance_harmonic * f0_hz, (resonance_harmonic - 1) * f0_hz}, &amp);
  return {amp[0], amp[1]};
}

}  // namespace cranio::perception
