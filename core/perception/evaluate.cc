#include "perception/evaluate.h"

#include <limits>

#include "perception/cma_engine.h"

namespace cranio::perception {

std::string model_kind(const ModelFile& model) {
  const std::string kind = model.meta.value("kind", "");
  if (kind != "cma" && kind != "threshold")
    throw ModelFileError("model kind '" + kind + "' is neither 'cma' nor 'threshold'");
  return kind;
}

ThresholdParams threshold_params(const ModelFile& model) {
  return ThresholdParams::from_json(model.meta.value("threshold", nlohmann::json::object()));
}

AbfParams abf_params(const ModelFile& model) {
  return AbfParams::from_json(model.meta.value("abf", nlohmann::json::object()));
}

std::vector<TrialRun> run_detector(const ModelFile& model, const std::vector<Trial>& trials,
                                   const AbfParams& abf) {
  std::vector<TrialRun> runs;
  if (model_kind(model) == "threshold") {
    ThresholdDetector detector(threshold_params(model));
    for (const auto& t : trials) {
      detector.reset();
      TrialRun r;
      for (size_t k = 0; k < t.cycles(); ++k) r.raw_state.push_back(detector.step(t.frame(k)[6]));
      runs.push_back(std::move(r));
    }
    return runs;
  }
  CmaEngine engine(model);
  AdaptiveBayesianFilter filter(abf);
  for (const auto& t : trials) {
    engine.reset();
    filter.reset();
    TrialRun r;
    for (size_t k = 0; k < t.cycles(); ++k) {
      Belief o;
      engine.step(t.frame(k), o.data());
      r.raw.push_back(o);
      r.raw_state.push_back(argmax(o));
      r.abf_state.push_back(filter.step(o));
      r.belief.push_back(filter.belief());
    }
    runs.push_back(std::move(r));
  }
  return runs;
}

std::vector<std::vector<int>> refilter(const std::vector<TrialRun>& runs, const AbfParams& abf,
                                       const std::vector<std::vector<bool>>* rearm_before) {
  std::vector<std::vector<int>> states;
  AdaptiveBayesianFilter filter(abf);
  for (size_t i = 0; i < runs.size(); ++i) {
    filter.reset();
    std::vector<int> s;
    s.reserve(runs[i].raw.size());
    for (size_t k = 0; k < runs[i].raw.size(); ++k) {
      if (rearm_before && k < (*rearm_before)[i].size() && (*rearm_before)[i][k]) filter.rearm();
      s.push_back(filter.step(runs[i].raw[k]));
    }
    states.push_back(std::move(s));
  }
  return states;
}

namespace {

double cost(const Scores& s) {
  // A layer the filter never enters costs a second per trial, like a very late detection.
  double layer = 0;
  for (int k = 1; k < kNumStates - 1; ++k)
    layer += s.delay[static_cast<size_t>(k)].mean_s + 1.0 * s.delay[static_cast<size_t>(k)].missed;
  return 1000.0 * (s.premature_trials + s.missed_breakthrough) + s.delay[kBreak].median_s +
         0.2 * s.delay[kBreak].p95_s + 0.05 * layer;
}

}  // namespace

namespace {

// How close the filter came to a premature lock: the largest breakthrough belief before the
// true breakthrough, over all trials. Settings that stay far from it generalise better.
double premature_margin(const std::vector<Trial>& val, const std::vector<TrialRun>& runs,
                        const AbfParams& p) {
  AdaptiveBayesianFilter filter(p);
  double worst = 0;
  for (size_t i = 0; i < runs.size(); ++i) {
    filter.reset();
    for (size_t k = 0; k < runs[i].raw.size(); ++k) {
      filter.step(runs[i].raw[k]);
      const double onset = val[i].onset_s[kBreak];
      if (onset >= 0 && val[i].decision_time_s(k) >= onset) break;
      worst = std::max(worst, filter.belief()[kBreak]);
    }
  }
  return worst;
}

}  // namespace

AbfTuning tune_abf(const std::vector<Trial>& val, const std::vector<TrialRun>& runs) {
  AbfTuning best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (double alpha_st : {0.3, 0.6, 0.9})
    for (double alpha_tr : {0.8, 1.0})
      for (double lambda_bst : {1.0, 2.0, 4.0, 8.0})
        for (double tau : {0.2, 0.4, 0.6})
          for (double lambda_pen : {0.3, 0.6, 0.9})
            for (double p_break : {0.1, 0.2, 0.4}) {
              AbfParams p;
              p.alpha_st = alpha_st;
              p.alpha_tr = alpha_tr;
              p.lambda_bst = lambda_bst;
              p.tau = tau;
              p.lambda_pen = lambda_pen;
              p.A[kCort2][kCort2] = 1 - p_break;
              p.A[kCort2][kBreak] = p_break;
              const Scores s = score(val, refilter(runs, p));
              ++best.candidates;
              // A close call costs like 50 ms of delay per unit of belief.
              const double c = cost(s) + 0.05 * premature_margin(val, runs, p);
              if (c < best_cost) {
                best_cost = c;
                best.params = p;
                best.scores = s;
              }
            }
  return best;
}

ThresholdParams tune_threshold(const std::vector<Trial>& trials) {
  ThresholdParams best;
  double best_cost = std::numeric_limits<double>::infinity();
  ModelFile m;
  m.meta["kind"] = "threshold";
  for (double smoothing : {0.2, 0.4, 0.7})
    for (double drop : {0.3, 0.5, 0.7, 0.85})
      for (double falling : {0.0, 0.05, 0.2})
        for (double min_peak : {2.0, 5.0, 10.0}) {
          ThresholdParams p;
          p.smoothing = smoothing;
          p.drop_fraction = drop;
          p.falling_n_per_cycle = falling;
          p.min_peak_n = min_peak;
          m.meta["threshold"] = p.to_json();
          std::vector<std::vector<int>> states;
          for (auto& r : run_detector(m, trials, {})) states.push_back(std::move(r.raw_state));
          const Scores s = score(trials, states, false);
          const double c =
              1000.0 * (s.premature_trials + s.missed_breakthrough) + s.delay[kBreak].median_s;
          if (c < best_cost) {
            best_cost = c;
            best = p;
          }
        }
  return best;
}

ReplayResult replay_recording(const ModelFile& model, const recording::Recording& rec,
                              const std::string& name) {
  if (model_kind(model) != "cma") throw std::invalid_argument("replay needs a CMA model");
  const FeatureConfig features = FeatureConfig::from_json(model.meta.at("features"));
  const size_t lag = rec.metadata.value("state_lag_cycles", size_t{1});
  size_t first = 0;
  while (first < rec.cycles.size() && rec.cycles[first].state < 0) ++first;
  if (first < lag || first >= rec.cycles.size())
    throw std::invalid_argument(name + ": no live perception states to replay");
  const Trial t = make_trial(rec, features, name, first - lag, false);
  // Where the live run re-armed the filter (the executor refused its lock, ABI 1.2): the
  // recorded cycle whose state came first from the re-armed filter, as trial cycle k.
  std::vector<std::vector<bool>> rearm_before(1, std::vector<bool>(t.cycles(), false));
  for (const auto& e : rec.events)
    if (e.type == "perception_rearmed" && e.details.contains("cycle") &&
        e.details["cycle"].is_number_unsigned()) {
      const size_t c = e.details["cycle"].get<size_t>();
      if (c >= first && c - first < t.cycles()) rearm_before[0][c - first] = true;
    }
  const auto runs = run_detector(model, {t}, abf_params(model));
  const std::vector<int> states = refilter(runs, abf_params(model), &rearm_before)[0];
  ReplayResult r;
  for (size_t k = 0; k < states.size() && first + k < rec.cycles.size(); ++k) {
    const int replayed = states[k];
    const int live = rec.cycles[first + k].state;
    if (live < 0) continue;
    ++r.compared;
    r.equal += live == replayed;
    if (r.recorded_breakthrough_cycle < 0 && live == 4)
      r.recorded_breakthrough_cycle = static_cast<long>(first + k);
    if (r.replayed_breakthrough_cycle < 0 && replayed == 4)
      r.replayed_breakthrough_cycle = static_cast<long>(first + k);
  }
  return r;
}

}  // namespace cranio::perception
