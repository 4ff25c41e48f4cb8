// Tool frames along a path (paper §IV-A, last paragraph): the tool axis (TCP Y) is tilted by θ
// from the local tangent towards -n̂ (into the bone), X is x_init orthogonalised against Y,
// Z = X × Y. Then quaternion sign continuity, 1-D Gaussian smoothing and arc-length resampling
// with slerp.
#pragma once

#include "planning/plan_types.h"
#include "planning/spiral.h"

namespace cranio::planning {

// Raw frames at each dense point (central-difference tangents).
std::vector<Eigen::Quaterniond> tool_frames(const std::vector<SpiralPoint>& path,
                                            const Eigen::Vector3d& n, const Eigen::Vector3d& x_init,
                                            double tilt_rad);

// Flips signs so consecutive quaternions are in the same hemisphere.
void make_sign_continuous(std::vector<Eigen::Quaterniond>& q);

// Gaussian smoothing of the quaternion components (σ in samples), renormalised. Assumes
// sign continuity. σ = 0 leaves them as they are.
void smooth(std::vector<Eigen::Quaterniond>& q, double sigma_samples);

// Resamples to equal arc-length spacing; positions linear, orientations slerp, φ/α linear,
// ξ = s / length. Always keeps the first and last point.
std::vector<Waypoint> resample(const std::vector<SpiralPoint>& path,
                               const std::vector<Eigen::Quaterniond>& q, double spacing_mm,
                               double* length_mm);

}  // namespace cranio::planning
