// Runs a detector (a CMA model file, or the force-drop baseline) over trials the way the
// plugin does in the control cycle, with and without the ABF, and tunes the ABF on held-out
// validation trials.
#pragma once

#include <optional>
#include <vector>

#include "perception/abf.h"
#include "perception/dataset.h"
#include "perception/metrics.h"
#include "perception/model_file.h"
#include "perception/threshold_detector.h"

namespace cranio::perception {

struct TrialRun {
  std::vector<Belief> raw;     // O_t per cycle (empty for the threshold detector)
  std::vector<Belief> belief;  // b_t per cycle (empty without ABF)
  std::vector<int> raw_state;  // argmax O_t (the threshold detector's own state)
  std::vector<int> abf_state;  // s_t (empty without ABF)
};

// "cma" or "threshold", from meta.kind; throws ModelFileError otherwise.
std::string model_kind(const ModelFile& model);
ThresholdParams threshold_params(const ModelFile& model);
// The model's tuned ABF settings (meta.abf) over the defaults.
AbfParams abf_params(const ModelFile& model);

// One run per trial. For a CMA model, also the ABF with `abf`.
std::vector<TrialRun> run_detector(const ModelFile& model, const std::vector<Trial>& trials,
                                   const AbfParams& abf);

// Re-filters the raw posteriors of `runs` with another ABF setting; `rearm_before[i][k]`, when
// given, re-arms run i's filter before its cycle k (where a live executor refused the lock).
std::vector<std::vector<int>> refilter(
    const std::vector<TrialRun>& runs, const AbfParams& abf,
    const std::vector<std::vector<bool>>* rearm_before = nullptr);

// Re-runs a CMA model and its ABF on a live recording (a session's or cranio-experiment's)
// and compares every cycle's state with the one recorded live. metadata.state_lag_cycles says
// whether a state was stored with its own cycle (0, sessions) or the next (1, the default).
struct ReplayResult {
  size_t compared = 0, equal = 0;
  long recorded_breakthrough_cycle = -1, replayed_breakthrough_cycle = -1;
};
ReplayResult replay_recording(const ModelFile& model, const recording::Recording& rec,
                              const std::string& name);

struct AbfTuning {
  AbfParams params;
  Scores scores;
  int candidates = 0;
};
// Grid search on validation runs: no premature breakthrough and none missed first, then the
// shortest median breakthrough delay, then the shortest mean layer delays.
AbfTuning tune_abf(const std::vector<Trial>& val, const std::vector<TrialRun>& runs);
// Same idea for the baseline, on training trials.
ThresholdParams tune_threshold(const std::vector<Trial>& trials);

}  // namespace cranio::perception
