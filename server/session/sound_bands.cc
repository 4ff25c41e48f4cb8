#include "session/sound_bands.h"

#include <algorithm>
#include <cmath>

namespace cranio::session {

SoundBands::SoundBands()
    : in_(kN),
      out_(fftw_alloc_complex(kN / 2 + 1)),
      plan_(fftw_plan_dft_r2c_1d(kN, in_.data(), out_, FFTW_ESTIMATE)) {}

SoundBands::~SoundBands() {
  fftw_destroy_plan(plan_);
  fftw_free(out_);
}

std::array<double, SoundBands::kBands> SoundBands::compute(const float* samples, size_t count,
                                                           double rate_hz) {
  std::array<double, kBands> db;
  db.fill(-120);
  const size_t n = std::min<size_t>(count, kN);
  if (n < 16 || rate_hz <= 0) return db;
  std::fill(in_.begin(), in_.end(), 0.0);
  for (size_t i = 0; i < n; ++i)
    in_[i] = samples[i] * (0.5 - 0.5 * std::cos(2 * M_PI * double(i) / double(n - 1)));
  fftw_execute(plan_);
  const double lo = 100, hi = std::min(20000.0, rate_hz / 2);
  std::array<double, kBands> power{};
  for (int k = 1; k <= kN / 2; ++k) {
    const double f = k * rate_hz / kN;
    if (f < lo || f >= hi) continue;
    const int b = std::min(kBands - 1, int(kBands * std::log(f / lo) / std::log(hi / lo)));
    power[size_t(b)] += out_[k][0] * out_[k][0] + out_[k][1] * out_[k][1];
  }
  // Normalised so a full-scale sine reads about 0 dB in its band.
  const double norm = 4.0 / (double(n) * double(n) * 0.25);
  for (int b = 0; b < kBands; ++b)
    if (power[size_t(b)] > 0) db[size_t(b)] = 10 * std::log10(power[size_t(b)] * norm);
  return db;
}

}  // namespace cranio::session
