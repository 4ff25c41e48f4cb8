#include "planning/spiral.h"

#include <algorithm>
#include <cmath>

namespace cranio::planning {

double blend_alpha(double phi_rad, double phi_start_rad, double theta_total_rad) {
  return std::clamp((phi_rad - phi_start_rad) / theta_total_rad, 0.0, 1.0);
}

namespace {

// Contour value at a wrapped angle φ̃, linear between the samples φ_j = 2πj/m.
struct Lookup {
  const std::vector<ContourSample>& c;
  void at(double phi_rad, double* rho, double* z) const {
    const int m = static_cast<int>(c.size());
    double x = std::fmod(phi_rad, 2 * M_PI);
    if (x < 0) x += 2 * M_PI;
    const double s = x / (2 * M_PI) * m;
    const int j0 = static_cast<int>(std::floor(s)) % m;
    const int j1 = (j0 + 1) % m;
    const double w = s - std::floor(s);
    *rho = (1 - w) * c[j0].rho_mm + w * c[j1].rho_mm;
    *z = (1 - w) * c[j0].z_mm + w * c[j1].z_mm;
  }
};

}  // namespace

Spiral make_spiral(const Contours& contours, const CylinderFrame& frame, const PlanRequest& req) {
  Spiral s;
  for (size_t j = 0; j < contours.outer.size(); ++j)
    s.delta_h_mm = std::max(s.delta_h_mm, contours.outer[j].z_mm - contours.inner[j].z_mm);
  s.n_turns = std::max(1, static_cast<int>(std::ceil(s.delta_h_mm / req.depth_per_turn_mm - 1e-9)));
  s.theta_total_rad = 2 * M_PI * s.n_turns;
  const Lookup outer{contours.outer}, inner{contours.inner};
  const int per_turn = req.samples_per_turn;
  auto sample = [&](double phi, double alpha, int turn) {
    double ro, zo, ri, zi;
    outer.at(phi, &ro, &zo);
    inner.at(phi, &ri, &zi);
    const double rho = (1 - alpha) * ro + alpha * ri;  // eq. (3)
    const double z = (1 - alpha) * zo + alpha * zi;
    return SpiralPoint{frame.point(phi, rho, z), phi, alpha, turn};
  };
  const int main_samples = s.n_turns * per_turn;
  for (int k = 0; k <= main_samples; ++k) {
    const double phi = req.phi_start_rad + 2 * M_PI * k / per_turn;
    s.main_path.push_back(sample(phi, blend_alpha(phi, req.phi_start_rad, s.theta_total_rad),
                                 std::min(k / per_turn, s.n_turns - 1)));
  }
  const double phi_end = req.phi_start_rad + s.theta_total_rad;
  for (int k = 0; k <= per_turn; ++k) {
    const double phi = phi_end + 2 * M_PI * k / per_turn;  // (φ_end, φ_end + 2π], α = 1
    s.aux_path.push_back(sample(phi, 1.0, s.n_turns));
  }
  return s;
}

}  // namespace cranio::planning
