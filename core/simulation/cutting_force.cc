#include "simulation/cutting_force.h"

#include <Eigen/Geometry>
#include <cmath>

namespace cranio::simulation {

double cutting_force_n(const CutterParams& p, double removed_mm3, double dt_s, double feed_mm_s,
                       double density_g_cm3, double engaged_radius_mm) {
  if (removed_mm3 <= 0 || dt_s <= 0) return 0;
  const double f0_hz = p.spindle_rpm / 60.0;
  // Chip thickness per tooth; a floor keeps a near-zero feed (dwelling) finite.
  const double h_mm = std::max(1e-5, std::abs(feed_mm_s)) / (p.flutes * f0_hz);
  const double u = p.u0_n_mm2 * std::pow(h_mm / p.h0_mm, -p.size_exponent) *
                   (density_g_cm3 / p.rho_cortical_g_cm3);
  const double q_mm3_s = removed_mm3 / dt_s;
  // Edge speed at the engaged radius (never below a quarter of the ball: the tip's edge speed
  // goes to zero, where the ball rubs rather than cuts).
  const double r = std::max(0.25 * p.radius_mm, engaged_radius_mm);
  const double v_c_mm_s = 2 * M_PI * f0_hz * r;
  return u * q_mm3_s / v_c_mm_s;
}

ForceSensor::ForceSensor(const CutterParams& cutter, const SensorNoise& noise, double rate_hz,
                         uint64_t seed)
    : cutter_(cutter), noise_(noise), rate_hz_(rate_hz), rng_(seed) {}

void ForceSensor::sample(const Eigen::Vector3d& force_n, double t0_s, int count,
                         std::array<double, 6>* out) {
  const double tooth_hz = cutter_.flutes * cutter_.spindle_rpm / 60.0;
  const double dt = 1.0 / rate_hz_;
  const double drift_step = noise_.drift_n_per_sqrt_s * std::sqrt(dt);
  for (int k = 0; k < count; ++k) {
    const double t = t0_s + k * dt;
    // The 1 kHz sensor aliases the kHz tooth ripple; what it keeps is a beat that follows
    // the force, which is what a real F/T sensor behind a spindle shows.
    const double ripple = 1.0 + noise_.ripple_fraction * std::sin(2 * M_PI * tooth_hz * t);
    for (int a = 0; a < 3; ++a) {
      ar_[a] = noise_.ar_coefficient * ar_[a] + noise_.white_n * gauss_(rng_);
      bias_[a] += drift_step * gauss_(rng_);
    }
    const Eigen::Vector3d f = force_n * ripple + ar_ + bias_;
    // Torque about the TCP from a force applied at the ball's centre, one radius back along Y.
    const Eigen::Vector3d lever(0, -cutter_.radius_mm, 0);
    const Eigen::Vector3d tq = lever.cross(f);
    out[k] = {f.x(), f.y(), f.z(), tq.x(), tq.y(), tq.z()};
  }
}

}  // namespace cranio::simulation
