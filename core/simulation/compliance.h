// The tool's axial compliance: cutting thrust pushes the tool back along its axis by F/k,
// reached with a first-order lag (arm + spindle mount). So the tip lags inside bone and springs
// forward when the bone gives way — the cause of overshoot at breakthrough.
//
// The thrust is stiff in the tip's advance (F ≈ c·v, c ≈ 10 N per mm/s), so each step solves
// the deflection implicitly with c from the previous step; an explicit step chatters in and out
// of the bone at 1 kHz.
#pragma once

#include <algorithm>
#include <cmath>

namespace cranio::simulation {

class AxialCompliance {
 public:
  AxialCompliance(double stiffness_n_per_mm, double time_constant_s, double dt_s)
      : k_(stiffness_n_per_mm), dt_(dt_s), lag_(1.0 - std::exp(-dt_s / time_constant_s)) {}

  // `along_mm`: how far the undeflected tip moved into the material this step, measured from
  // the previous actual tip. Updates the deflection and returns the actual advance (≥ 0).
  double step(double along_mm) {
    const double relaxed = (1 - lag_) * deflection_;
    const double beta = lag_ * force_per_speed_ / (dt_ * k_);
    double next = (relaxed + beta * along_mm) / (1 + beta);
    if (along_mm - next < 0) next = relaxed;  // not advancing: not cutting
    deflection_ = next;
    return std::max(0.0, along_mm - next);
  }

  // After the step's removal: the thrust it caused, for the next step's c.
  void observe(double thrust_n, double advance_mm, bool removed_anything) {
    if (advance_mm > 1e-9 && thrust_n > 0)
      force_per_speed_ = thrust_n / (advance_mm / dt_);
    else if (!removed_anything)
      force_per_speed_ = 0;
  }

  double deflection_mm() const { return deflection_; }

 private:
  double k_, dt_, lag_;
  double deflection_ = 0, force_per_speed_ = 0;
};

}  // namespace cranio::simulation
