#include "perception/ring_calibration.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "perception/tone_meter.h"

namespace cranio::perception {
namespace {

double median(std::vector<double> v) {
  auto mid = v.begin() + static_cast<long>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

struct Sample {
  double left_mm, log_excess;
};

// One plate's cutting cycles: the bone left under the tip and log(excess / idle level).
std::vector<Sample> plate_samples(const recording::Recording& rec, size_t index,
                                  const RingCalibrationOptions& o) {
  const std::string where = "plate recording " + std::to_string(index) + ": ";
  const auto& m = rec.metadata;
  const auto number = [&](const char* key) {
    return m.contains(key) && m[key].is_number() ? m[key].get<double>() : 0.0;
  };
  if (!m.contains("trial") || m["trial"] != "plate")
    throw std::invalid_argument(where + "not a plate trial");
  if (!m.contains("layers_mm") || !m["layers_mm"].is_array() || m["layers_mm"].empty())
    throw std::invalid_argument(where + "no layers_mm in its metadata");
  double thickness_mm = 0;
  for (const auto& t : m["layers_mm"]) {
    if (!t.is_number() || !(t.get<double>() >= 0))
      throw std::invalid_argument(where + "layers_mm must hold thicknesses in mm");
    thickness_mm += t.get<double>();
  }
  const double rate_hz = number("audio_rate_hz"), rpm = number("spindle_rpm");
  if (!(rate_hz > 0) || !(rpm > 0))
    throw std::invalid_argument(where + "no audio_rate_hz or spindle_rpm in its metadata");
  // Cycle c's audio as the recorder cut it: [round(c·rate/100), round((c+1)·rate/100)).
  const auto sample_at = [&](size_t c) {
    return static_cast<size_t>(std::llround(static_cast<double>(c) * rate_hz / 100.0));
  };
  if (rec.audio.size() < sample_at(rec.cycles.size()))
    throw std::invalid_argument(where + "its audio is shorter than its cycles");
  // The plate's surface at z = 0, its underside at −thickness; the tip is the ball's lowest
  // point, straight down.
  std::vector<double> air_ring, air_ratio;
  std::vector<std::pair<double, RingTones>> cut;
  bool touched = false;
  for (size_t c = 0; c < rec.cycles.size(); ++c) {
    const double tip_z = rec.cycles[c].tcp_measured[2];
    const RingTones t = ring_tones(rec.audio.data() + sample_at(c), sample_at(c + 1) - sample_at(c),
                                   rate_hz, rpm, o.harmonic);
    touched = touched || tip_z <= o.air_above_mm;
    if (!touched) {
      if (t.reference_amplitude > 0) {
        air_ring.push_back(t.ring_amplitude);
        air_ratio.push_back(t.ring_amplitude / t.reference_amplitude);
      }
      continue;
    }
    const double left_mm = tip_z + thickness_mm;
    if (left_mm >= o.min_left_mm && left_mm <= o.max_left_mm) cut.push_back({left_mm, t});
  }
  if (static_cast<int>(air_ring.size()) < o.min_air_cycles)
    throw std::invalid_argument(where + std::to_string(air_ring.size()) +
                                " cycles in air before the plate, " +
                                std::to_string(o.min_air_cycles) + " needed");
  const double idle = median(air_ring), ratio = median(air_ratio);
  if (!(idle > 0)) throw std::invalid_argument(where + "the harmonic is silent in air");
  std::vector<Sample> out;
  for (const auto& [left_mm, t] : cut) {
    const double excess = t.ring_amplitude - ratio * t.reference_amplitude;
    if (excess > 0) out.push_back({left_mm, std::log(excess / idle)});
  }
  return out;
}

}  // namespace

RingCalibration fit_ring_calibration(const std::vector<recording::Recording>& plates,
                                     const RingCalibrationOptions& o) {
  if (plates.empty()) throw std::invalid_argument("no plate recordings to calibrate the ring on");
  if (o.min_air_cycles < 1) throw std::invalid_argument("min_air_cycles must be at least 1");
  std::vector<Sample> all;
  for (size_t i = 0; i < plates.size(); ++i) {
    const auto s = plate_samples(plates[i], i, o);
    all.insert(all.end(), s.begin(), s.end());
  }
  if (all.size() < 20)
    throw std::invalid_argument("only " + std::to_string(all.size()) +
                                " cutting cycles with a ring to fit, 20 needed");
  // log(excess / idle) = log(gain) − left / decay: a line in left_mm.
  const double n = static_cast<double>(all.size());
  double mx = 0, my = 0;
  for (const auto& s : all) mx += s.left_mm, my += s.log_excess;
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0;
  for (const auto& s : all) {
    sxx += (s.left_mm - mx) * (s.left_mm - mx);
    sxy += (s.left_mm - mx) * (s.log_excess - my);
  }
  const double slope = sxx > 0 ? sxy / sxx : 0;
  if (!(slope < 0))
    throw std::invalid_argument("the ring does not fall with the bone left: no calibration");
  RingCalibration r;
  r.decay_mm = -1 / slope;
  r.gain_at_0 = std::exp(my - slope * mx);
  r.plates = static_cast<int>(plates.size());
  r.cycles = static_cast<int>(all.size());
  double se = 0;
  for (const auto& s : all) {
    const double predicted_left = r.decay_mm * (std::log(r.gain_at_0) - s.log_excess);
    se += (predicted_left - s.left_mm) * (predicted_left - s.left_mm);
  }
  r.rms_mm = std::sqrt(se / n);
  return r;
}

}  // namespace cranio::perception
