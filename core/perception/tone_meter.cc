#include "perception/tone_meter.h"

#include <algorithm>
#include <cmath>

namespace cranio::perception {

double tone_amplitude(const float* samples, size_t n, double rate_hz, double frequency_hz) {
  if (n < 16 || !(frequency_hz > 0 && frequency_hz < rate_hz / 2)) return 0;
  // Hann window: neighbouring spindle harmonics (±f₀, ≥ 6 bins away in 10 ms) leak < 0.1 %.
  const double w = 2 * M_PI * frequency_hz / rate_hz, coeff = 2 * std::cos(w);
  const double step = 2 * M_PI / static_cast<double>(n - 1);
  double s1 = 0, s2 = 0, window_sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const double hann = 0.5 - 0.5 * std::cos(step * static_cast<double>(i));
    window_sum += hann;
    const double s0 = hann * samples[i] + coeff * s1 - s2;
    s2 = s1;
    s1 = s0;
  }
  const double power = s1 * s1 + s2 * s2 - coeff * s1 * s2;
  return 2 * std::sqrt(std::max(0.0, power)) / window_sum;
}

}  // namespace cranio::perception
