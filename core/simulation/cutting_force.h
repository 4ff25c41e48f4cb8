// Cutting force of the 4 mm ball-end cutter (see docs/simulator.md for every parameter's source).
//
// Chip thickness per tooth is microns (2 mm/s at 40,000 rpm with 6 flutes: 0.5 µm), where the
// specific cutting energy rises steeply as chips thin (the size effect). So a Kienzle-type law:
//   u(h) = u0 · (h / h0)^(−m),  scaled by local density ρ / ρ_cortical,
//   F_c = u · Q / v_c          (cutting power over cutting speed),
// with Q the removed volume rate and v_c the edge speed at the engaged radius. The force the
// F/T sensor sees is split into a feed-opposing part and a thrust along the tool axis, with
// ripple at the tooth-passing frequency, AR(1) noise and a slow bias drift.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <random>

namespace cranio::simulation {

struct CutterParams {
  double radius_mm = 2.0;      // 4 mm ball [C, seed paper]
  int flutes = 6;              // [A]
  double spindle_rpm = 40000;  // [C] 20k–80k in the literature
  double u0_n_mm2 = 1200;  // 1.2 J/mm³ at h0 [A, calibrated: ≈10 N plunging cortical at 1 mm/s]
  double h0_mm = 0.010;    // reference chip thickness [A]
  double size_exponent = 0.5;        // m [A]
  double rho_cortical_g_cm3 = 1.85;  // [C] NBS/Hubbell
  double thrust_ratio = 0.6;         // thrust / cutting force [A]
  double feed_ratio = 0.8;           // feed-opposing / cutting force [A]
};

// Mean cutting force magnitude (N) for removing `removed_mm3` in `dt_s` at feed `feed_mm_s`,
// with a removed-volume-weighted density. Zero when nothing was removed.
double cutting_force_n(const CutterParams& p, double removed_mm3, double dt_s, double feed_mm_s,
                       double density_g_cm3, double engaged_radius_mm);

struct SensorNoise {
  double white_n = 0.15;             // AR(1) innovation sd [A]
  double ar_coefficient = 0.8;       // [A]
  double ripple_fraction = 0.15;     // tooth-passing ripple amplitude / force [A]
  double drift_n_per_sqrt_s = 0.05;  // bias random walk [A]
};

// The 6-axis F/T sensor at 1 kHz: turns the mean force of a control step into samples.
class ForceSensor {
 public:
  ForceSensor(const CutterParams& cutter, const SensorNoise& noise, double rate_hz, uint64_t seed);
  // Writes `count` samples (Fx Fy Fz N, Tx Ty Tz N·mm, sensor = TCP frame) for a step whose
  // mean force vector is `force_n` (in the TCP frame) starting at time t0_s.
  void sample(const Eigen::Vector3d& force_n, double t0_s, int count, std::array<double, 6>* out);
  double rate_hz() const { return rate_hz_; }

 private:
  CutterParams cutter_;
  SensorNoise noise_;
  double rate_hz_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  Eigen::Vector3d ar_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_ = Eigen::Vector3d::Zero();
};

}  // namespace cranio::simulation
