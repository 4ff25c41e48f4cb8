#include "planning/tool_orientation.h"

#include <algorithm>
#include <cmath>

namespace cranio::planning {

std::vector<Eigen::Quaterniond> tool_frames(const std::vector<SpiralPoint>& path,
                                            const Eigen::Vector3d& n, const Eigen::Vector3d& x_init,
                                            double tilt_rad) {
  std::vector<Eigen::Quaterniond> out;
  const size_t count = path.size();
  out.reserve(count);
  Eigen::Vector3d last_tangent = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < count; ++k) {
    const auto& prev = path[k == 0 ? 0 : k - 1].position_mm;
    const auto& next = path[k + 1 < count ? k + 1 : k].position_mm;
    Eigen::Vector3d t = next - prev;
    t = t.norm() > 1e-12 ? t.normalized() : last_tangent;
    last_tangent = t;
    // m: the part of n̂ orthogonal to the tangent; the tool leans from t towards -m.
    Eigen::Vector3d m = n - n.dot(t) * t;
    m = m.norm() > 1e-9 ? m.normalized() : n;
    const Eigen::Vector3d y = (std::cos(tilt_rad) * t - std::sin(tilt_rad) * m).normalized();
    Eigen::Vector3d x = x_init - x_init.dot(y) * y;
    if (x.norm() < 1e-6) x = t - t.dot(y) * y;  // x_init along the tool axis: use the tangent
    x.normalize();
    const Eigen::Vector3d z = x.cross(y);
    Eigen::Matrix3d r;
    r.col(0) = x;
    r.col(1) = y;
    r.col(2) = z;
    out.emplace_back(r);
    out.back().normalize();
  }
  return out;
}

void make_sign_continuous(std::vector<Eigen::Quaterniond>& q) {
  for (size_t k = 1; k < q.size(); ++k)
    if (q[k].dot(q[k - 1]) < 0) q[k].coeffs() = -q[k].coeffs();
}

void smooth(std::vector<Eigen::Quaterniond>& q, double sigma_samples) {
  if (sigma_samples <= 0 || q.size() < 3) return;
  const int half = static_cast<int>(std::ceil(3 * sigma_samples));
  std::vector<double> w(static_cast<size_t>(2 * half + 1));
  for (int i = -half; i <= half; ++i)
    w[static_cast<size_t>(i + half)] = std::exp(-0.5 * (i * i) / (sigma_samples * sigma_samples));
  const std::vector<Eigen::Quaterniond> src = q;
  const int n = static_cast<int>(src.size());
  for (int k = 0; k < n; ++k) {
    Eigen::Vector4d acc = Eigen::Vector4d::Zero();
    for (int i = -half; i <= half; ++i) {
      const int idx = std::clamp(k + i, 0, n - 1);  // edges: repeat the end frames
      acc += w[static_cast<size_t>(i + half)] * src[static_cast<size_t>(idx)].coeffs();
    }
    q[static_cast<size_t>(k)].coeffs() = acc.normalized();
  }
}

std::vector<Waypoint> resample(const std::vector<SpiralPoint>& path,
                               const std::vector<Eigen::Quaterniond>& q, double spacing_mm,
                               double* length_mm) {
  std::vector<double> s(path.size(), 0.0);
  for (size_t k = 1; k < path.size(); ++k)
    s[k] = s[k - 1] + (path[k].position_mm - path[k - 1].position_mm).norm();
  const double total = s.empty() ? 0 : s.back();
  *length_mm = total;
  std::vector<Waypoint> out;
  if (path.empty()) return out;
  const int count = std::max(1, static_cast<int>(std::ceil(total / spacing_mm - 1e-9)));
  size_t seg = 0;
  for (int i = 0; i <= count; ++i) {
    const double target = std::min(total, total * i / count);  // equal spacing ≤ spacing_mm
    while (seg + 2 < path.size() && s[seg + 1] < target) ++seg;
    const size_t a = seg, b = std::min(seg + 1, path.size() - 1);
    const double span = s[b] - s[a];
    const double w = span > 0 ? std::clamp((target - s[a]) / span, 0.0, 1.0) : 0.0;
    Waypoint wp;
    wp.position_mm = (1 - w) * path[a].position_mm + w * path[b].position_mm;
    wp.orientation = q[a].slerp(w, q[b]).normalized();
    wp.phi_rad = (1 - w) * path[a].phi_rad + w * path[b].phi_rad;
    wp.alpha = (1 - w) * path[a].alpha + w * path[b].alpha;
    wp.turn = w < 0.5 ? path[a].turn : path[b].turn;
    wp.progress = total > 0 ? target / total : 1.0;
    out.push_back(wp);
  }
  return out;
}

}  // namespace cranio::planning
