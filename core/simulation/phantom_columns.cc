#include "simulation/phantom_columns.h"

#include <boost/math/tools/toms748_solve.hpp>
#include <cstdint>
#include <functional>

#include <algorithm>
#include <cmath>

namespace cranio::simulation {
namespace {

// Largest t in [lo, hi] where f changes from > 0 (above) to <= 0: a scan brackets it, then
// TOMS 748 (Alefeld, Potra & Shi; Boost.Math) closes the bracket to 1e-9 mm in a handful of
// evaluations where bisection took 40 (building a window's 100 k columns took a tenth of a
// spiral trial).
bool last_crossing(const std::function<double(double)>& f, double hi, double lo, double step,
                   double* t_out) {
  double t_prev = hi, f_prev = f(hi);
  if (f_prev <= 0) return false;  // not outside at the top of the search
  for (double t = hi - step; t >= lo; t -= step) {
    const double ft = f(t);
    if (ft <= 0) {
      if (ft == 0) {
        *t_out = t;
        return true;
      }
      std::uintmax_t iterations = 30;
      const auto tol = [](double a, double b) { return std::abs(b - a) <= 1e-9; };
      const auto [a, b] =
          boost::math::tools::toms748_solve(f, t, t_prev, ft, f_prev, tol, iterations);
      *t_out = 0.5 * (a + b);
      return true;
    }
    t_prev = t;
    f_prev = ft;
  }
  return false;
}

}  // namespace

Column phantom_column(const phantom::PhantomSkull& skull, const Eigen::Vector3d& p,
                      const Eigen::Vector3d& c, double search_mm) {
  Column col{0, 0, 0, 0, false};
  auto outside_outer = [&](double t) {
    const Eigen::Vector3d x = p + t * c;
    return x.norm() - skull.outer_radius_mm(x);
  };
  // The line passes through p, which lies near the outer surface: look close first (a window
  // of ±16 mm on a skull of radius 70 mm sags by under 2 mm), then everywhere.
  double t_outer = 0;
  if (!last_crossing(outside_outer, 5.0, -5.0, 0.25, &t_outer) &&
      !last_crossing(outside_outer, search_mm, -search_mm, 0.5, &t_outer))
    return col;
  auto outside_inner = [&](double t) {
    const Eigen::Vector3d x = p + t * c;
    return x.norm() - (skull.outer_radius_mm(x) - skull.thickness_mm(x));
  };
  // Bone is at least thickness_min_mm thick: start the inner search just above that.
  double t_inner = 0;
  const double skip = std::max(0.0, skull.params().thickness_min_mm - 0.5);
  if (!last_crossing(outside_inner, t_outer - skip, -search_mm, 0.25, &t_inner)) return col;
  const auto layers = skull.layers(p + t_outer * c);
  col.z_outer = static_cast<float>(t_outer);
  col.z_inner = static_cast<float>(t_inner);
  const double along = t_outer - t_inner;
  const double k = along / layers.total_mm;  // radial → along-line
  col.z_outer_table = static_cast<float>(t_outer - k * layers.outer_table_mm);
  col.z_inner_table = static_cast<float>(t_inner + k * layers.inner_table_mm);
  col.bone = true;
  return col;
}

Column anatomy_column(const phantom::AnatomicalSkull& skull, const Eigen::Vector3d& p_mm,
                      const Eigen::Vector3d& c) {
  // 20 mm either way: the grid plane lies within a few mm of the outer surface over a window,
  // and the vault is ≤ 12 mm thick (thickness_map.h).
  const phantom::LayerDepths l = skull.along_line(p_mm, c, 20.0);
  Column col{};
  if (!l.bone) return col;
  col.z_outer = static_cast<float>(l.outer_mm);
  col.z_outer_table = static_cast<float>(l.outer_table_mm);
  col.z_inner_table = static_cast<float>(l.inner_table_mm);
  col.z_inner = static_cast<float>(l.inner_mm);
  col.bone = true;
  return col;
}

}  // namespace cranio::simulation
