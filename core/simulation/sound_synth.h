// Milling sound at the microphone (see docs/simulator.md for sources and assumptions):
//   s(t) = Σ_k a_k(t) sin(2π k f0 t + φ_k)   spindle harmonics, f0 = rpm / 60
//        + a_z(t) sin(2π z f0 t)              tooth passing
//        + broadband noise ∝ cutting force
//        + short broadband bursts where the diploë density jumps (they fool a threshold)
//        + real background noise (a recorded machine room, looped)
// Harmonic amplitudes rise with the cutting force, and a thin-plate resonance grows as the
// remaining bone under the tool thins; after breakthrough only the idle spindle remains.
#pragma once

#include <complex>
#include <cstdint>
#include <filesystem>
#include <random>
#include <vector>

#include "simulation/cutting_force.h"

namespace cranio::simulation {

struct SoundParams {
  double rate_hz = 44100;                // [C] common microphone rate
  int harmonics = 9;                     // [C] Sun 2025 used the first 9
  double idle_amplitude = 0.02;          // spindle alone, first harmonic [A]
  double cut_amplitude_per_n = 0.012;    // [A]
  double tooth_amplitude_per_n = 0.008;  // [A]
  double broadband_per_n = 0.004;        // [A]
  double resonance_gain = 0.25;          // thin-plate resonance at zero remaining bone [A]
  double resonance_length_mm = 0.8;      // it grows as exp(−remaining / this) [A]
  int resonance_harmonic = 4;            // the harmonic the plate resonance excites [A]
  double burst_amplitude = 0.15;         // [A]
  double burst_duration_s = 0.004;       // [A]
  double background_gain = 0.25;         // [A]
};

struct StepAcoustics {
  double force_n = 0;         // mean cutting force this step
  double remaining_mm = 1e9;  // bone left under the ball's lowest point
  bool spindle_on = true;
  bool burst = false;  // a density jump was cut this step
};

// When cutting makes a burst: the removed-volume-weighted density rises above its slow trend
// (200 ms average) while in the diploë. The ball's shell spans 2 mm of depth, so a 0.3 mm
// strut of 1.5 g/cm³ lifts the mean by ~0.1 g/cm³ over the trend; the smooth texture barely
// moves it [A].
class BurstDetector {
 public:
  explicit BurstDetector(double dt_s) : rate_(dt_s / 0.2) {}
  bool update(double removed_density_g_cm3, bool in_diploe) {
    const bool burst = in_diploe && removed_density_g_cm3 - trend_ > 0.06;
    trend_ += rate_ * (removed_density_g_cm3 - trend_);
    return burst;
  }

 private:
  double rate_;
  double trend_ = 0;
};

// Mono samples of a WAV file resampled (linearly) to rate_hz, from libsndfile. Throws
// std::runtime_error if the file cannot be read.
std::vector<float> load_wav_mono(const std::filesystem::path& file, double rate_hz);

class SoundSynth {
 public:
  SoundSynth(const SoundParams& params, const CutterParams& cutter, uint64_t seed,
             std::vector<float> background);
  // Appends `count` samples for a step (phase-continuous across calls). Allocation-free.
  void synthesize(const StepAcoustics& step, int count, float* out);
  double rate_hz() const { return p_.rate_hz; }

 private:
  double tone_frequency_hz(int k) const;  // 0: the tooth tone, k ≥ 1: harmonic k
  SoundParams p_;
  CutterParams cutter_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::vector<float> background_;
  size_t background_at_ = 0;
  uint64_t n_ = 0;  // samples produced
  std::vector<double> phase_offsets_;
  // Each tone as a unit phasor turned by a fixed rotor per sample (one complex multiply instead
  // of a sin: the sin was a third of a spiral trial's time), set exactly from n_ at the start of
  // every call so rounding cannot accumulate past one step. [0] the tooth tone, [k] harmonic k.
  // Real and imaginary parts apart: std::complex's multiply checks for NaN on every product.
  std::vector<double> phasor_re_, phasor_im_, rotor_re_, rotor_im_;
  double burst_left_s_ = 0;
  double smoothed_[3] = {0, 0, 0};  // cut, tooth, resonance amplitudes, slewed per sample
};

}  // namespace cranio::simulation
