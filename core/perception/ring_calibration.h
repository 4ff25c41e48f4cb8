// The spindle's ring calibration from plates of known thickness: the two numbers the executor
// turns the thin-plate ring's level into the bone left under the tool with
// (ExecutorParams::ring_gain_at_0, ring_decay_mm; docs/execution.md). A plate milled straight
// down (the paper's rib experiment, `cranio-sim plates`, or a real plate recorded with its
// layers in the metadata) gives, each 10 ms cycle, the ring pair (tone_meter.h) and the bone
// left under the tip (the measured tip above the plate's underside); in air before the first
// contact, the harmonics' idle levels. The excess of the ring over what the load gives it,
// over the idle level, is fitted as gain · exp(−left / decay) by least squares on its log.
// The recording's frame is the plate's: its surface at z = 0, the measured TCP the ball's
// lowest point, milled straight down along −z (as `cranio-sim plates` writes them); a real
// plate is recorded the same way.
#pragma once

#include <vector>

#include "recording/recording.h"

namespace cranio::perception {

struct RingCalibration {
  double gain_at_0 = 0;  // the excess at no bone left, over the harmonic's idle level
  double decay_mm = 0;
  int plates = 0;     // recordings used
  int cycles = 0;     // cutting cycles fitted
  double rms_mm = 0;  // the fit's error as bone left, root mean square
};

struct RingCalibrationOptions {
  int harmonic = 4;           // the spindle's resonance harmonic (LoopOptions::ring_harmonic)
  double min_left_mm = 0.1;   // cycles with this much bone left or more …
  double max_left_mm = 2.5;   // … up to this (deeper the ring is lost in the cutting noise)
  double air_above_mm = 0.1;  // air: the tip this far above the plate's surface
  int min_air_cycles = 8;
};

// Throws std::invalid_argument naming the recording and what it lacks (not a plate, no layers,
// no audio, too few air cycles), or when the fit is degenerate (fewer than 20 cycles, a ring
// that does not fall with thickness).
RingCalibration fit_ring_calibration(const std::vector<recording::Recording>& plates,
                                     const RingCalibrationOptions& options = {});

}  // namespace cranio::perception
