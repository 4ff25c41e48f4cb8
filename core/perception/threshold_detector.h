// The classic baseline: a force-drop breakthrough detector in the style of Ong & Bouazza-Marouf
// (1999): low-pass the cutting force, track its peak since contact, and declare breakthrough
// when the force has fallen by a fraction of that peak while still falling. It knows nothing
// of layers: it reports air (no contact yet), "cutting" (reported as outer cortical) or
// breakthrough, and latches the latter.
#pragma once

#include <nlohmann/json.hpp>

namespace cranio::perception {

struct ThresholdParams {
  double smoothing = 0.3;             // EMA weight of the newest cycle
  double contact_n = 1.0;             // |F| above this means the tool is cutting
  double min_peak_n = 3.0;            // no breakthrough before the force has reached this
  double drop_fraction = 0.5;         // declare when the force is below (1 − this) × peak …
  double falling_n_per_cycle = 0.05;  // … and falling at least this fast

  nlohmann::json to_json() const;
  static ThresholdParams from_json(const nlohmann::json& j);  // throws std::invalid_argument
};

class ThresholdDetector {
 public:
  explicit ThresholdDetector(const ThresholdParams& p = {}) : p_(p) {}
  void reset();
  // force_n: this cycle's mean |F| (feature force_norm_N). Returns 0, 1 or 4.
  int step(double force_n);
  bool locked() const { return locked_; }

 private:
  ThresholdParams p_;
  double filtered_ = 0, peak_ = 0;
  bool contact_ = false, locked_ = false, started_ = false;
};

}  // namespace cranio::perception
