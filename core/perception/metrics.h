// Scores a detector's per-cycle states against the truth of held-out trials, in the terms of
// the paper's Fig. confusion_matrices: confusion matrix, per-class accuracy, breakthrough
// accuracy, detection delay per transition, and premature breakthrough declarations.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "perception/dataset.h"

namespace cranio::perception {

struct DelayStats {
  int n = 0, missed = 0;
  double mean_s = 0, sd_s = 0, median_s = 0, p95_s = 0;
  nlohmann::json to_json() const;
};

struct Scores {
  std::array<std::array<int64_t, kNumStates>, kNumStates> confusion{};  // [truth][predicted]
  std::array<double, kNumStates> class_accuracy{};  // recall per truth class (NaN: no frames)
  double accuracy = 0;
  double breakthrough_accuracy = 0;          // breakthrough vs not, over every cycle
  std::array<DelayStats, kNumStates> delay;  // [k]: entering state k (k = 1 … 4)
  int trials = 0, premature_trials = 0, missed_breakthrough = 0;
  bool layer_aware = true;  // false for a detector that only knows contact / breakthrough
  nlohmann::json to_json() const;
};

// predicted[i][k]: the state the detector reported at the end of cycle k of trials[i].
Scores score(const std::vector<Trial>& trials, const std::vector<std::vector<int>>& predicted,
             bool layer_aware = true);

}  // namespace cranio::perception
