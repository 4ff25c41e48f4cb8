// The ring's estimate of the bone left under the tool, through the whole chain a host runs:
// the simulator's spindle sound, the tone meter's ring pair per 10 ms cycle, the ring sensor's
// air levels and smoothing, and the executor's default calibration (ExecutorParams); and that
// calibration fitted back from simulated plates of known thickness (ring_calibration.h).
#include <gtest/gtest.h>

#include <vector>

#include "execution/completion.h"
#include "execution/executor.h"
#include "perception/ring_calibration.h"
#include "perception/tone_meter.h"
#include "simulation/cutting_force.h"
#include "simulation/plate_trial.h"
#include "simulation/sound_synth.h"

namespace cranio::execution {
namespace {

constexpr int kSamples = 441;  // one 10 ms cycle at 44.1 kHz

class Spindle {
 public:
  Spindle() : synth_(simulation::SoundParams{}, simulation::CutterParams{}, 11, {}) {}
  perception::RingTones cycle(double force_n, double remaining_mm) {
    simulation::StepAcoustics step;
    step.force_n = force_n;
    step.remaining_mm = remaining_mm;
    std::vector<float> s(kSamples);
    synth_.synthesize(step, kSamples, s.data());
    return perception::ring_tones(s.data(), s.size(), 44100, simulation::CutterParams{}.spindle_rpm,
                                  simulation::SoundParams{}.resonance_harmonic);
  }

 private:
  simulation::SoundSynth synth_;
};

TEST(RingEstimate, TheDefaultCalibrationReadsTheSimulatorsBoneLeftWithinATenthOfAMillimetre) {
  const ExecutorParams p;
  for (double force_n : {3.0, 8.0}) {
    for (double remaining_mm : {0.2, 0.5, 1.0, 1.5, 2.0, 2.5}) {
      Spindle spindle;
      RingSensor ring(p.ring_excess, 30);
      for (int i = 0; i < 40; ++i) {
        const auto t = spindle.cycle(0, 1e9);
        ring.learn_air(t.ring_amplitude, t.reference_amplitude);
      }
      ASSERT_TRUE(ring.ready());
      for (int i = 0; i < 60; ++i) {  // 0.6 s: the smoothing (0.1 s) has settled
        const auto t = spindle.cycle(force_n, remaining_mm);
        ring.update(t.ring_amplitude, t.reference_amplitude, 0.01);
      }
      ASSERT_TRUE(ring.heard()) << remaining_mm << " mm at " << force_n << " N";
      EXPECT_NEAR(ring.remaining_mm(p.ring_gain_at_0, p.ring_decay_mm), remaining_mm, 0.1)
          << remaining_mm << " mm at " << force_n << " N";
    }
  }
}

TEST(RingEstimate, NoRingNoEstimate) {
  const ExecutorParams p;
  Spindle spindle;
  RingSensor ring(p.ring_excess, 30);
  for (int i = 0; i < 40; ++i) {
    const auto t = spindle.cycle(0, 1e9);
    ring.learn_air(t.ring_amplitude, t.reference_amplitude);
  }
  for (int i = 0; i < 60; ++i) {  // cutting 6 mm above the inner surface: no ring heard
    const auto t = spindle.cycle(5, 6.0);
    ring.update(t.ring_amplitude, t.reference_amplitude, 0.01);
  }
  EXPECT_FALSE(ring.heard());
  EXPECT_TRUE(std::isinf(ring.remaining_mm(p.ring_gain_at_0, p.ring_decay_mm)));
  EXPECT_TRUE(std::isinf(RingSensor().remaining_mm(p.ring_gain_at_0, p.ring_decay_mm)));
}

}  // namespace
}  // namespace cranio::execution

namespace cranio::perception {
namespace {

std::vector<recording::Recording> simulated_plates(int count, uint64_t first_seed) {
  std::vector<recording::Recording> plates;
  for (int i = 0; i < count; ++i) {
    simulation::PlateTrialParams p;
    p.seed = first_seed + uint64_t(i);
    p.start_above_mm = 1.5;  // a second of air at the slowest feed: the idle levels
    plates.push_back(simulation::simulate_plate_trial(p));
  }
  return plates;
}

TEST(RingCalibration, PlatesOfKnownThicknessGiveBackTheSimulatorsResonance) {
  // The simulator's ring: 0.25 · exp(−left / 0.8 mm) over the idle 4th harmonic's 0.02 / 4.
  const RingCalibration c = fit_ring_calibration(simulated_plates(6, 4100));
  EXPECT_EQ(c.plates, 6);
  EXPECT_GT(c.cycles, 200);
  EXPECT_NEAR(c.gain_at_0, 50, 50 * 0.15);
  EXPECT_NEAR(c.decay_mm, 0.8, 0.8 * 0.1);
  EXPECT_LT(c.rms_mm, 0.2);
  // … and what the executor ships with is that calibration.
  const execution::ExecutorParams defaults;
  EXPECT_NEAR(defaults.ring_gain_at_0, c.gain_at_0, 50 * 0.15);
  EXPECT_NEAR(defaults.ring_decay_mm, c.decay_mm, 0.8 * 0.1);
}

TEST(RingCalibration, ARecordingThatIsNotAPlateOrHasNoAirIsRefusedByName) {
  auto plates = simulated_plates(1, 4200);
  auto message = [](const std::vector<recording::Recording>& r) {
    try {
      fit_ring_calibration(r);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message({}).find("no plate recordings"), std::string::npos);
  auto spiral = plates[0];
  spiral.metadata["trial"] = "spiral";
  EXPECT_NE(message({plates[0], spiral}).find("plate recording 1: not a plate"), std::string::npos);
  auto no_layers = plates[0];
  no_layers.metadata.erase("layers_mm");
  EXPECT_NE(message({no_layers}).find("layers_mm"), std::string::npos);
  simulation::PlateTrialParams p;
  p.seed = 4201;
  p.start_above_mm = 0.01;  // starts on the plate: no air
  EXPECT_NE(message({simulation::simulate_plate_trial(p)}).find("cycles in air"),
            std::string::npos);
}

}  // namespace
}  // namespace cranio::perception
