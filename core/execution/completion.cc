#include "execution/completion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace cranio::execution {

void ContactSensor::reset() {
  n_ = 0;
  ready_ = false;
  force_limit_n_ = sound_limit_ = 0;
}

namespace {
// The median of v[0, n) (reorders v).
double median(std::array<double, ContactSensor::kMaxAir>& v, int n) {
  auto mid = v.begin() + n / 2;
  std::nth_element(v.begin(), mid, v.begin() + n);
  return *mid;
}
}  // namespace

void ContactSensor::learn_air(double force_n, double sound_rms) {
  if (ready_ || !std::isfinite(force_n) || !std::isfinite(sound_rms)) return;
  force_[size_t(n_)] = force_n;
  sound_[size_t(n_)] = sound_rms;
  if (++n_ < std::clamp(p_.air_cycles, 1, kMaxAir)) return;
  auto f = force_;
  const double f_med = median(f, n_);
  for (int i = 0; i < n_; ++i) f[size_t(i)] = std::abs(force_[size_t(i)] - f_med);
  const double sigma = 1.4826 * median(f, n_);
  auto s = sound_;
  const double s_med = median(s, n_);
  force_limit_n_ = f_med + std::max(p_.force_margin_n, p_.force_sd_factor * sigma);
  sound_limit_ = p_.sound_ratio * std::max(s_med, 1e-6);
  ready_ = true;
}

bool ContactSensor::in_contact(double force_n, double sound_rms) const {
  if (!ready_) return false;
  return force_n > force_limit_n_ || sound_rms > sound_limit_;
}

void RingSensor::reset() {
  n_ = 0;
  ready_ = false;
  ratio_ = limit_ = smoothed_ = loudness_ = ring_air_ = 0;
}

bool RingSensor::update(double ring_amplitude, double reference_amplitude, double dt_s) {
  if (!ready_ || !std::isfinite(ring_amplitude) || !std::isfinite(reference_amplitude))
    return heard();
  // Clipped at twice the limit: a loud ring (thin bone, the last cycles before the tip is
  // through) would otherwise hold the smoothed level above the limit for ~0.4 s after it has
  // stopped, 0.4–0.8 mm along the contour; clipped, it falls below in 0.07 s.
  const double raw = excess(ring_amplitude, reference_amplitude);
  const double e = std::min(raw, 2 * limit_);
  const double w = 1 - std::exp(-dt_s / 0.1);
  smoothed_ += w * (e - smoothed_);
  loudness_ += w * (raw - loudness_);
  return heard();
}

void RingSensor::learn_air(double ring_amplitude, double reference_amplitude) {
  if (ready_ || !std::isfinite(ring_amplitude) || !(reference_amplitude > 0) ||
      !std::isfinite(reference_amplitude))
    return;
  ring_[size_t(n_)] = ring_amplitude;
  reference_[size_t(n_)] = reference_amplitude;
  if (++n_ < std::clamp(air_cycles_, 1, kMaxAir)) return;
  std::array<double, kMaxAir> v{};
  for (int i = 0; i < n_; ++i) v[size_t(i)] = ring_[size_t(i)] / reference_[size_t(i)];
  ratio_ = median(v, n_);
  for (int i = 0; i < n_; ++i) v[size_t(i)] = ring_[size_t(i)];
  const double ring_air = median(v, n_);
  for (int i = 0; i < n_; ++i)
    v[size_t(i)] = std::abs(ring_[size_t(i)] - ratio_ * reference_[size_t(i)]);
  const double sigma = 1.4826 * median(v, n_);  // the excess is ≈ 0 in air: its MAD about 0
  // A floor under the level: a silent microphone must not make every click a ring.
  limit_ = std::max({excess_fraction_ * ring_air, 5 * sigma, 1e-5});
  ring_air_ = ring_air;
  ready_ = true;
}

double RingSensor::remaining_mm(double gain_at_0, double decay_mm) const {
  if (!heard() || !(ring_air_ > 0) || !(loudness_ > 0))
    return std::numeric_limits<double>::infinity();
  return std::max(0.0, decay_mm * std::log(gain_at_0 * ring_air_ / loudness_));
}

void ArcMap::reset(const Eigen::Vector3d& centre_mm, const Eigen::Vector3d& n,
                   const Eigen::Vector3d& u) {
  frame_.reset(centre_mm, n, u);
  offset_mm_.fill(0);
  contact_.fill(0);
  cycles_.fill(0);
  cutting_.fill(true);  // nothing is known to be through yet
  cap_mm_.fill(std::numeric_limits<double>::infinity());
  thinnest_mm_.fill(std::numeric_limits<double>::infinity());
  heard_before_seam_.fill(false);
}

int ArcMap::arc_of(const Eigen::Vector3d& p) const {
  return frame_.bin_of(p, kArcs);
}

double ArcMap::offset_at(const Eigen::Vector3d& p) const {
  // Arc i's offset holds at its centre (i + ½)·15°; linear in angle between neighbours.
  const double x = frame_.of(p) / (2 * M_PI) * kArcs - 0.5;
  const double f = std::floor(x);
  const int i = (static_cast<int>(f) % kArcs + kArcs) % kArcs, j = (i + 1) % kArcs;
  const double w = x - f;
  return (1 - w) * offset_mm_[size_t(i)] + w * offset_mm_[size_t(j)];
}

void ArcMap::hear(const Eigen::Vector3d& p, bool contact, double remaining_mm, bool seam) {
  const size_t a = size_t(arc_of(p));
  if (seam && heard_before_seam_[a]) return;
  if (!seam) heard_before_seam_[a] = true;
  ++cycles_[a];
  if (contact) ++contact_[a];
  thinnest_mm_[a] = std::min(thinnest_mm_[a], remaining_mm);
}

int ArcMap::end_pass(double min_fraction, double step_mm, double cap_mm, int* capped) {
  return end_pass_by(
      min_fraction,
      [&](int, double offset_mm, double, double arc_cap_mm) {
        return offset_mm + step_mm <= std::min(cap_mm, arc_cap_mm) + 1e-9 ? offset_mm + step_mm
                                                                          : offset_mm;
      },
      capped);
}

bool ArcMap::quiet(const Eigen::Vector3d& p) const {
  return !cutting_[size_t(arc_of(p))];
}

double ArcMap::max_offset_mm() const {
  return *std::max_element(offset_mm_.begin(), offset_mm_.end());
}

}  // namespace cranio::execution
