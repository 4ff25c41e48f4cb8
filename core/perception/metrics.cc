#include "perception/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cranio::perception {
namespace {

DelayStats stats(std::vector<double> v, int missed) {
  DelayStats s;
  s.n = static_cast<int>(v.size());
  s.missed = missed;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0, sq = 0;
  for (double x : v) sum += x;
  s.mean_s = sum / s.n;
  for (double x : v) sq += (x - s.mean_s) * (x - s.mean_s);
  s.sd_s = s.n > 1 ? std::sqrt(sq / (s.n - 1)) : 0;
  auto quantile = [&](double q) {
    const double pos = q * (s.n - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(v.size() - 1, lo + 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
  };
  s.median_s = quantile(0.5);
  s.p95_s = quantile(0.95);
  return s;
}

}  // namespace

nlohmann::json DelayStats::to_json() const {
  return {{"n", n},       {"missed", missed},     {"mean_s", mean_s},
          {"sd_s", sd_s}, {"median_s", median_s}, {"p95_s", p95_s}};
}

nlohmann::json Scores::to_json() const {
  nlohmann::json j = {{"accuracy", accuracy},
                      {"breakthrough_accuracy", breakthrough_accuracy},
                      {"trials", trials},
                      {"premature_trials", premature_trials},
                      {"missed_breakthrough", missed_breakthrough},
                      {"layer_aware", layer_aware},
                      {"confusion", confusion}};
  nlohmann::json acc = nlohmann::json::array(), delays = nlohmann::json::object();
  for (double a : class_accuracy)
    acc.push_back(std::isnan(a) ? nlohmann::json() : nlohmann::json(a));
  j["class_accuracy"] = acc;
  for (int k = 1; k < kNumStates; ++k)
    delays[std::to_string(k)] = delay[static_cast<size_t>(k)].to_json();
  j["delay"] = delays;
  return j;
}

Scores score(const std::vector<Trial>& trials, const std::vector<std::vector<int>>& predicted,
             bool layer_aware) {
  if (trials.size() != predicted.size()) throw std::invalid_argument("one prediction per trial");
  Scores s;
  s.layer_aware = layer_aware;
  s.trials = static_cast<int>(trials.size());
  std::array<std::vector<double>, kNumStates> delays;
  std::array<int, kNumStates> missed{};
  int64_t total = 0, correct = 0, bt_correct = 0;
  for (size_t i = 0; i < trials.size(); ++i) {
    const Trial& t = trials[i];
    const auto& p = predicted[i];
    if (p.size() != t.cycles()) throw std::invalid_argument(t.name + ": one prediction per cycle");
    for (size_t k = 0; k < t.cycles(); ++k) {
      const int truth = t.labels[k], pred = std::clamp(p[k], 0, kNumStates - 1);
      ++s.confusion[static_cast<size_t>(truth)][static_cast<size_t>(pred)];
      ++total;
      correct += truth == pred;
      bt_correct += (truth == kBreak) == (pred == kBreak);
    }
    bool premature = false;
    for (int state = 1; state < kNumStates; ++state) {
      const double onset = t.onset_s[static_cast<size_t>(state)];
      if (state == kBreak) {
        for (size_t k = 0; k < t.cycles(); ++k)
          if (p[k] == kBreak && (onset < 0 || t.decision_time_s(k) < onset)) premature = true;
      }
      if (onset < 0 || (!layer_aware && state != kBreak)) continue;
      double found = -1;
      for (size_t k = 0; k < t.cycles(); ++k)
        if (t.decision_time_s(k) >= onset && p[k] == state) {
          found = t.decision_time_s(k) - onset;
          break;
        }
      if (found < 0)
        ++missed[static_cast<size_t>(state)];
      else
        delays[static_cast<size_t>(state)].push_back(found);
    }
    s.premature_trials += premature;
  }
  for (int c = 0; c < kNumStates; ++c) {
    int64_t row = 0;
    for (int k = 0; k < kNumStates; ++k)
      row += s.confusion[static_cast<size_t>(c)][static_cast<size_t>(k)];
    s.class_accuracy[static_cast<size_t>(c)] =
        row ? double(s.confusion[static_cast<size_t>(c)][static_cast<size_t>(c)]) / double(row)
            : std::numeric_limits<double>::quiet_NaN();
  }
  s.accuracy = total ? double(correct) / double(total) : 0;
  s.breakthrough_accuracy = total ? double(bt_correct) / double(total) : 0;
  for (int k = 1; k < kNumStates; ++k)
    s.delay[static_cast<size_t>(k)] =
        stats(delays[static_cast<size_t>(k)], missed[static_cast<size_t>(k)]);
  s.missed_breakthrough = missed[kBreak];
  return s;
}

}  // namespace cranio::perception
