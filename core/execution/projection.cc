#include "execution/projection.h"

#include <algorithm>
#include <limits>

namespace cranio::execution {

Projection project_on_aux(const Eigen::Vector3d& p_bt, const Path& aux, const Eigen::Vector3d& n) {
  // Work in the plane ⊥ n̂: the closest point of each segment's shadow to p_bt's shadow.
  auto lateral = [&](const Eigen::Vector3d& x) { return x - x.dot(n) * n; };
  const Eigen::Vector3d target = lateral(p_bt);
  Projection best;
  best.lateral_mm = std::numeric_limits<double>::infinity();
  const auto& pts = aux.points();
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    const Eigen::Vector3d a = lateral(pts[i].p_mm), b = lateral(pts[i + 1].p_mm);
    const Eigen::Vector3d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((target - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (a + t * ab - target).norm();
    if (d < best.lateral_mm) {
      best.lateral_mm = d;
      best.p_ref_mm = pts[i].p_mm + t * (pts[i + 1].p_mm - pts[i].p_mm);
      best.s_ref_mm = pts[i].s_mm + t * (pts[i + 1].s_mm - pts[i].s_mm);
    }
  }
  best.delta_mm = (p_bt - best.p_ref_mm).dot(n) * n;
  return best;
}

}  // namespace cranio::execution
