// The amplitude of one tone in a control cycle's audio: a Hann-windowed single-bin DFT
// (Goertzel's recurrence). Completion by sensing listens for the thin-plate ring on the
// spindle's resonance harmonic (docs/execution.md); one bin per cycle is all it needs, where
// the perception's FFT serves 24 bands to the network.
#pragma once

#include <cstddef>

namespace cranio::perception {

// Peak amplitude (full scale) of a sinusoid at `frequency_hz` in samples[0, n) at `rate_hz`;
// 0 for fewer than 16 samples or a frequency outside (0, rate/2). No allocation.
double tone_amplitude(const float* samples, size_t n, double rate_hz, double frequency_hz);

// The thin-plate ring's pair, as every host hands it to the executor (ExecutorInput): the
// spindle's resonance harmonic k and the harmonic k − 1 below it, whose ratio in air lets
// the executor tell the ring from a cutting load that raises every harmonic alike.
struct RingTones {
  double ring_amplitude = 0, reference_amplitude = 0;
};
RingTones ring_tones(const float* samples, size_t n, double rate_hz, double spindle_rpm,
                     int resonance_harmonic);

}  // namespace cranio::perception
