#include "perception/threshold_detector.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cranio::perception {

nlohmann::json ThresholdParams::to_json() const {
  return {{"smoothing", smoothing},
          {"contact_n", contact_n},
          {"min_peak_n", min_peak_n},
          {"drop_fraction", drop_fraction},
          {"falling_n_per_cycle", falling_n_per_cycle}};
}

ThresholdParams ThresholdParams::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("threshold settings must be a JSON object");
  ThresholdParams p;
  for (const auto& [key, value] : j.items()) {
    if (!value.is_number()) throw std::invalid_argument("threshold." + key + " must be a number");
    const double v = value.get<double>();
    if (key == "smoothing")
      p.smoothing = v;
    else if (key == "contact_n")
      p.contact_n = v;
    else if (key == "min_peak_n")
      p.min_peak_n = v;
    else if (key == "drop_fraction")
      p.drop_fraction = v;
    else if (key == "falling_n_per_cycle")
      p.falling_n_per_cycle = v;
    else
      throw std::invalid_argument("threshold." + key + " is not a detector setting");
  }
  if (!(p.smoothing > 0 && p.smoothing <= 1))
    throw std::invalid_argument("threshold.smoothing must be in (0, 1]");
  if (!(p.drop_fraction > 0 && p.drop_fraction < 1))
    throw std::invalid_argument("threshold.drop_fraction must be in (0, 1)");
  return p;
}

void ThresholdDetector::reset() {
  filtered_ = peak_ = 0;
  contact_ = locked_ = started_ = false;
}

int ThresholdDetector::step(double force_n) {
  if (locked_) return 4;
  const double previous = filtered_;
  filtered_ = started_ ? p_.smoothing * force_n + (1 - p_.smoothing) * filtered_ : force_n;
  started_ = true;
  if (filtered_ > p_.contact_n) contact_ = true;
  if (!contact_) return 0;
  peak_ = std::max(peak_, filtered_);
  const bool dropped = filtered_ < (1 - p_.drop_fraction) * peak_;
  const bool falling = previous - filtered_ > p_.falling_n_per_cycle;
  if (peak_ >= p_.min_peak_n && dropped && falling) {
    locked_ = true;
    return 4;
  }
  return 1;
}

}  // namespace cranio::perception
