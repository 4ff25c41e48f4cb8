// The resonance tone's amplitude in one control cycle of audio (441 samples at 44.1 kHz).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "perception/tone_meter.h"

namespace cranio::perception {
namespace {

constexpr double kRate = 44100, kF0 = 40000.0 / 60;

std::vector<float> tones(const std::vector<std::pair<double, double>>& freq_amp, double noise_sd,
                         double phase = 0.3) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0, noise_sd);
  std::vector<float> s(441);
  for (size_t i = 0; i < s.size(); ++i) {
    double v = noise_sd > 0 ? g(rng) : 0;
    for (const auto& [f, a] : freq_amp) v += a * std::sin(2 * M_PI * f * double(i) / kRate + phase);
    s[i] = float(v);
  }
  return s;
}

TEST(ToneMeter, ReadsTheAmplitudeOfItsToneWhateverItsPhase) {
  for (double phase : {0.0, 1.1, 2.9}) {
    const auto s = tones({{4 * kF0, 0.07}}, 0, phase);
    EXPECT_NEAR(tone_amplitude(s.data(), s.size(), kRate, 4 * kF0), 0.07, 0.07 * 0.02);
  }
}

TEST(ToneMeter, TheNeighbouringSpindleHarmonicsAndNoiseDoNotLeakIn) {
  // The idle spindle (harmonics 0.02 / k) and the broadband noise of cutting, no ring: what the
  // fourth harmonic reads is its own 0.005, not its neighbours' 0.0067 and 0.004.
  const auto s = tones({{kF0, 0.02},
                        {2 * kF0, 0.01},
                        {3 * kF0, 0.0067},
                        {4 * kF0, 0.005},
                        {5 * kF0, 0.004},
                        {6 * kF0, 0.0033}},
                       0.004);
  EXPECT_NEAR(tone_amplitude(s.data(), s.size(), kRate, 4 * kF0), 0.005, 0.0012);
  const auto silent = tones({{3 * kF0, 0.0067}, {5 * kF0, 0.004}}, 0);
  EXPECT_LT(tone_amplitude(silent.data(), silent.size(), kRate, 4 * kF0), 0.0003);
}

TEST(ToneMeter, TooFewSamplesOrAFrequencyPastNyquistReadNothing) {
  const auto s = tones({{4 * kF0, 0.07}}, 0);
  EXPECT_EQ(tone_amplitude(s.data(), 8, kRate, 4 * kF0), 0.0);
  EXPECT_EQ(tone_amplitude(s.data(), s.size(), kRate, 30000), 0.0);
  EXPECT_EQ(tone_amplitude(s.data(), s.size(), kRate, 0), 0.0);
}

TEST(ToneMeter, TheRingPairIsTheResonanceHarmonicAndTheOneBelowIt) {
  // Harmonic 4 rings (0.03 over its 0.005), harmonic 3 does not: the pair a host hands on.
  const auto s = tones({{3 * kF0, 0.0067}, {4 * kF0, 0.035}, {5 * kF0, 0.004}}, 0);
  const RingTones t = ring_tones(s.data(), s.size(), kRate, 40000, 4);
  EXPECT_NEAR(t.ring_amplitude, 0.035, 0.035 * 0.02);
  EXPECT_NEAR(t.reference_amplitude, 0.0067, 0.0067 * 0.05);
}

}  // namespace
}  // namespace cranio::perception
