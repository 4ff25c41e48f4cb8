// The paper's rib experiment in simulation: a flat three-layer plate (bovine-rib-like),
// milled straight down by the 4 mm ball until past the inner surface. Produces a labelled
// recording (force 1 kHz, sound, cycles at 100 Hz, events) and the truth of the run.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>

#include "recording/recording.h"
#include "simulation/cutting_force.h"
#include "simulation/sound_synth.h"

namespace cranio::simulation {

struct PlateTrialParams {
  uint64_t seed = 1;
  // Unset: drawn from the seed within the ranges in docs/simulator.md.
  std::optional<double> outer_table_mm, diploe_mm, inner_table_mm;
  std::optional<double> feed_mm_s, spindle_rpm, diploe_density_g_cm3;
  // The ball starts in air this far above the surface; unset: 0.5–2 mm from the seed (the
  // registration puts the real start anywhere near the planned one).
  std::optional<double> start_above_mm;
  // The plan's thickness differs from the truth by this fraction (CT and registration error);
  // the progress ξ recorded per cycle follows the plan. Unset: ±15 % from the seed.
  std::optional<double> plan_thickness_error;
  double end_below_mm = 1.0;                  // and stops this far below the inner surface
  double stiffness_n_per_mm = 25;             // tool + robot compliance [A, seed-paper overshoot]
  double compliance_time_constant_s = 0.015;  // [A]
  double force_rate_hz = 1000;
  SoundParams sound;
  SensorNoise noise;
  std::filesystem::path background_wav;  // empty: no background
};

struct PlateTruth {
  double thickness_mm = 0;
  double planned_thickness_mm = 0;  // what ξ is measured against
  double breakthrough_time_s = -1;  // when the ball first exposed dura
  double overshoot_mm = 0;          // tip beyond the inner surface when it stopped descending
  double duration_s = 0;
};

recording::Recording simulate_plate_trial(const PlateTrialParams& params,
                                          PlateTruth* truth = nullptr);

}  // namespace cranio::simulation
