// Recordings as training and evaluation data: each cycle's raw feature frame (computed by the
// same StreamingFeatures the plugin runs), its truth label, and when each state began.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "perception/features.h"
#include "perception/net_config.h"
#include "recording/recording.h"

namespace cranio::perception {

struct Trial {
  std::string name;
  uint64_t seed = 0;
  int dim = 0;
  std::vector<float> frames;    // cycles × dim, raw (unnormalised)
  std::vector<uint8_t> labels;  // per cycle: the truth at the cycle's last force sample
  // Time each state first appears in the force stream (−1: never), and the cycle period.
  std::array<double, kNumStates> onset_s{-1, -1, -1, -1, -1};
  double cycle_s = 0.01;
  size_t first_cycle = 0;  // the recording's cycle that frame 0 is
  size_t cycles() const { return labels.size(); }
  const float* frame(size_t k) const { return frames.data() + k * static_cast<size_t>(dim); }
  // When the output of cycle k is available: the end of that cycle.
  double decision_time_s(size_t k) const {
    return static_cast<double>(first_cycle + k + 1) * cycle_s;
  }
};

// Throws recording::RecordingError / std::invalid_argument naming what is wrong: rates that
// differ from the feature configuration, no truth labels, no cycles.
// first_cycle: start the feature stream there (a replay of a live run whose perception began
// after an approach); frame 0 of the trial is then that cycle.
// require_labels false: a live recording without truth (every label 0), for replay only.
Trial make_trial(const recording::Recording& rec, const FeatureConfig& config,
                 const std::string& name, size_t first_cycle = 0, bool require_labels = true);
// Every *.crec in a folder, sorted by name.
std::vector<Trial> load_trials(const std::filesystem::path& folder, const FeatureConfig& config);

struct Normalization {
  std::vector<float> mean, std;
  nlohmann::json to_json() const { return {{"mean", mean}, {"std", std}}; }
};
Normalization fit_normalization(const std::vector<Trial>& trials);

}  // namespace cranio::perception
