#include "simulation/bone_dexels.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cranio::simulation {
namespace {

constexpr float kNoBone = -std::numeric_limits<float>::infinity();

}  // namespace

BoneDexels::BoneDexels(const DexelGridSpec& spec,
                       const std::function<Column(const Eigen::Vector3d&)>& column_at)
    : spec_(spec) {
  if (!(spec.spacing_mm > 0) || !(spec.half_width_mm > spec.spacing_mm))
    throw std::invalid_argument("dexel grid: need 0 < spacing_mm < half_width_mm");
  n_ = static_cast<int>(std::ceil(2 * spec.half_width_mm / spec.spacing_mm)) + 1;
  lines_.resize(static_cast<size_t>(n_) * static_cast<size_t>(n_));
  top_.assign(lines_.size(), kNoBone);
  z_inner_.assign(lines_.size(), kNoBone);
  for (int i = 0; i < n_; ++i)
    for (int j = 0; j < n_; ++j) {
      const size_t k = static_cast<size_t>(i) * n_ + j;
      Line& line = lines_[k];
      line.col = column_at(line_point(i, j));
      if (!line.col.bone) continue;
      z_inner_[k] = line.col.z_inner;
      if (line.col.z_outer > line.col.z_inner) {
        line.count = 1;
        line.iv[0] = {line.col.z_inner, line.col.z_outer};
        top_[k] = line.col.z_outer;
      }
    }
}

Eigen::Vector3d BoneDexels::line_point(int i, int j) const {
  const double x = -spec_.half_width_mm + i * spec_.spacing_mm;
  const double y = -spec_.half_width_mm + j * spec_.spacing_mm;
  return spec_.origin_mm + x * spec_.a + y * spec_.b;
}

bool BoneDexels::index_of(const Eigen::Vector3d& p, int* i, int* j) const {
  const Eigen::Vector3d r = p - spec_.origin_mm;
  *i = static_cast<int>(std::lround((r.dot(spec_.a) + spec_.half_width_mm) / spec_.spacing_mm));
  *j = static_cast<int>(std::lround((r.dot(spec_.b) + spec_.half_width_mm) / spec_.spacing_mm));
  return *i >= 0 && *j >= 0 && *i < n_ && *j < n_;
}

inline Layer BoneDexels::layer_of(const Column& c, double z) {
  if (!c.bone || z > c.z_outer || z < c.z_inner) return Layer::kAir;
  if (z >= c.z_outer_table) return Layer::kOuterCortical;
  if (z >= c.z_inner_table) return Layer::kCancellous;
  return Layer::kInnerCortical;
}

[[gnu::always_inline]] inline double BoneDexels::density_on_line(
    Line& line, double x, double y, double z, Layer layer, const DensityField& density) const {
  if (reference_)
    return density.at(spec_.origin_mm + x * spec_.a + y * spec_.b + z * spec_.c, layer);
  // Depth z is within ± half_width + the skull's thickness of the origin: the shifted cell
  // index is positive, and truncation is the floor.
  constexpr int32_t kShift = 1 << 20;
  const int32_t cell = static_cast<int32_t>(z * (1 / kDensityCellMm) + kShift);
  if (cell != line.rho_cell || static_cast<Layer>(line.rho_layer) != layer) {
    const double z_cell = (cell - kShift + 0.5) * kDensityCellMm;
    line.rho = density.at(spec_.origin_mm + x * spec_.a + y * spec_.b + z_cell * spec_.c, layer);
    line.rho_cell = cell;
    line.rho_layer = static_cast<uint8_t>(layer);
  }
  return line.rho;
}

// One piece [a, b] of a single layer: its volume to that layer, its mass to the sums.
[[gnu::always_inline]] inline void BoneDexels::add_piece(Line& line, float a, float b, double x,
                                                         double y, Cut* cut) {
  const double len = b - a;
  if (len <= 0) return;
  const double mid = 0.5 * (a + b);
  const Layer layer = layer_of(line.col, mid);
  const double vol = len * cut->cell_mm2;
  cut->e.removed_by_layer_mm3[static_cast<size_t>(layer)] += vol;
  const double uniform = cut->uniform_g_cm3[static_cast<size_t>(layer)];
  cut->mass += vol * (!std::isnan(uniform) ? uniform
                                           : density_on_line(line, x, y, mid, layer, cut->density));
}

[[gnu::always_inline]] inline void BoneDexels::account(Line& line, float a, float b, double x,
                                                       double y, Cut* cut) {
  const float z_it = line.col.z_inner_table, z_ot = line.col.z_outer_table;
  // A sliver within one layer (most cuts): the one piece the split below would leave, with
  // the same arithmetic.
  if (!cut->reference && (a >= z_ot || b <= z_it || (a >= z_it && b <= z_ot))) {
    add_piece(line, a, b, x, y, cut);
    return;
  }
  // Layer mix of the removed piece [a, b], split at the table boundaries.
  const float bounds[] = {a, std::clamp(z_it, a, b), std::clamp(z_ot, a, b), b};
  for (int q = 0; q < 3; ++q) {
    add_piece(line, bounds[q], bounds[q + 1], x, y, cut);
  }
}

[[gnu::always_inline]] inline void BoneDexels::cut_line(size_t k, double x, double y, double cz,
                                                        double room, Cut* cut) {
  Line& line = lines_[k];
  if (!line.col.bone) return;
  const double s = std::sqrt(room);
  const float lo = static_cast<float>(cz - s), hi = static_cast<float>(cz + s);
  if (lo < line.col.z_inner) {
    const double below = line.col.z_inner - lo;
    cut->e.max_penetration_mm = std::max(cut->e.max_penetration_mm, below);
  }
  const int count = line.count;
  if (count == 0) return;
  // The common case in milling: the ball takes the top of the highest interval (intervals are
  // kept in ascending order) and nothing below it. In place, the same arithmetic as below.
  Interval& top = line.iv[static_cast<size_t>(count - 1)];
  if (!cut->reference && lo > top.lo && lo < top.hi && hi >= top.hi &&
      (count == 1 || line.iv[static_cast<size_t>(count - 2)].hi <= lo)) {
    // lo > top.lo ≥ z_inner: this cut does not reach the inner surface.
    const double cut_here = top.hi - lo;
    account(line, lo, top.hi, x, y, cut);
    cut->e.removed_mm3 += cut_here * cut->cell_mm2;
    cut->e.contact_area_mm2 += cut->cell_mm2;
    top.hi = lo;
    top_[k] = lo;
    return;
  }
  bool overlaps = false;
  for (int m = 0; m < count && !overlaps; ++m)
    overlaps = std::max(line.iv[m].lo, lo) < std::min(line.iv[m].hi, hi);
  if (!overlaps) return;
  // Subtract [lo, hi] from every interval of the line.
  std::array<Interval, kMaxIntervals> kept;
  int n_kept = 0;
  double cut_here = 0;
  bool cut_to_inner = false;
  for (int m = 0; m < count; ++m) {
    const Interval iv = line.iv[m];
    const float a = std::max(iv.lo, lo), b = std::min(iv.hi, hi);
    if (a >= b) {
      if (n_kept < kMaxIntervals) kept[n_kept++] = iv;
      continue;
    }
    cut_here += b - a;
    if (a <= line.col.z_inner) cut_to_inner = true;
    account(line, a, b, x, y, cut);
    // Keep what lies outside [lo, hi]; a ball can split an interval in two.
    if (iv.lo < a && n_kept < kMaxIntervals) kept[n_kept++] = {iv.lo, a};
    if (b < iv.hi && n_kept < kMaxIntervals) kept[n_kept++] = {b, iv.hi};
  }
  if (cut_here > 0) {
    cut->e.removed_mm3 += cut_here * cut->cell_mm2;
    cut->e.contact_area_mm2 += cut->cell_mm2;
    if (cut_to_inner) cut->e.exposed_dura = true;
  }
  line.count = static_cast<uint8_t>(n_kept);
  line.iv = kept;
  float highest = kNoBone;
  for (int m = 0; m < n_kept; ++m) highest = std::max(highest, kept[m].hi);
  top_[k] = highest;
}

Engagement BoneDexels::remove_ball(const Eigen::Vector3d& centre, double radius,
                                   const DensityField& density) {
  const Eigen::Vector3d r = centre - spec_.origin_mm;
  const double cx = r.dot(spec_.a), cy = r.dot(spec_.b), cz = r.dot(spec_.c);
  // Locals: stores into the lines could alias the members as far as the compiler knows.
  const double h = spec_.spacing_mm, hw = spec_.half_width_mm, r2 = radius * radius;
  const bool reference = reference_;
  // The per-line density cache belongs to one field: another one (a caller that swaps fields)
  // starts it afresh.
  if (&density != cached_density_) {
    for (Line& line : lines_) line.rho_cell = -1;
    cached_density_ = &density;
  }
  Cut cut{density, {}, h * h, reference, {}, 0};
  for (size_t l = 0; l < 4; ++l)
    cut.uniform_g_cm3[l] = reference ? std::numeric_limits<double>::quiet_NaN()
                                     : density.uniform_g_cm3(static_cast<Layer>(l));
  const int n = n_;
  const int i0 = std::max(0, static_cast<int>(std::floor((cx - radius + hw) / h)));
  const int i1 = std::min(n - 1, static_cast<int>(std::ceil((cx + radius + hw) / h)));
  for (int i = i0; i <= i1; ++i) {
    const double x = -hw + i * h;
    const double dx2 = (x - cx) * (x - cx);
    if (dx2 >= r2) continue;
    // Only the chord of the disc on this row (one line of slack each side for rounding); the
    // reference path scans the square round the disc, as before.
    const double half = reference ? radius : std::sqrt(r2 - dx2);
    const int j0 = std::max(0, static_cast<int>(std::floor((cy - half + hw) / h)));
    const int j1 = std::min(n - 1, static_cast<int>(std::ceil((cy + half + hw) / h)));
    const size_t row = static_cast<size_t>(i) * static_cast<size_t>(n);
    if (reference) {
      for (int j = j0; j <= j1; ++j) {
        const double y = -hw + j * h;
        const double d2 = dx2 + (y - cy) * (y - cy);
        if (d2 < r2) cut_line(row + static_cast<size_t>(j), x, y, cz, r2 - d2, &cut);
      }
      continue;
    }
    // Most lines under the ball were cut on an earlier substep (the ball sits in its own
    // groove) and are above the dura: nothing to cut, nothing to measure. The lines that are
    // not are gathered first without a branch, in chunks, then cut in order.
    constexpr int kChunk = 64;
    std::array<uint8_t, kChunk> need;
    for (int jb = j0; jb <= j1; jb += kChunk) {
      const int len = std::min(j1 - jb + 1, kChunk);
      const float* top = top_.data() + row + static_cast<size_t>(jb);
      const float* z_inner = z_inner_.data() + row + static_cast<size_t>(jb);
      // The ball's surface over a line lies `clear` above a level there (the highest bone, the
      // inner surface) when clear ≥ √room: decided without the root, in float, four lines at a
      // time. The slack (1e-4 mm along the line, 1e-4 mm² under the root) covers float's
      // rounding and the reference's rounding of the ball's span with room to spare, so a line
      // is skipped only when the exact test would leave it untouched too.
      const float dxf2 = static_cast<float>(dx2), r2f = static_cast<float>(r2),
                  czf = static_cast<float>(cz), y0 = static_cast<float>(-hw + jb * h - cy),
                  hf = static_cast<float>(h);
      for (int t = 0; t < len; ++t) {
        const float dy = y0 + static_cast<float>(t) * hf;
        const float d2 = dxf2 + dy * dy;
        const float room = r2f - d2 + 1e-4f;
        const float clear_top = czf - top[t] - 1e-4f, clear_inner = czf - z_inner[t] - 1e-4f;
        const bool skip =
            (d2 >= r2f + 1e-4f) | ((clear_top > 0) & (clear_top * clear_top >= room) &
                                   (clear_inner > 0) & (clear_inner * clear_inner >= room));
        need[static_cast<size_t>(t)] = skip ? 0 : 1;
      }
      for (int t = 0; t < len; ++t) {
        if (!need[static_cast<size_t>(t)]) continue;
        const int j = jb + t;
        const double y = -hw + j * h;
        const double d2 = dx2 + (y - cy) * (y - cy);
        if (d2 >= r2) continue;  // the float test keeps a sliver of slack at the disc's edge
        cut_line(row + static_cast<size_t>(j), x, y, cz, r2 - d2, &cut);
      }
    }
  }
  Engagement& e = cut.e;
  if (e.removed_mm3 > 0) e.mean_density_g_cm3 = cut.mass / e.removed_mm3;
  total_removed_mm3_ += e.removed_mm3;
  max_penetration_mm_ = std::max(max_penetration_mm_, e.max_penetration_mm);
  dura_exposed_ = dura_exposed_ || e.exposed_dura;
  return e;
}

const Column* BoneDexels::column(const Eigen::Vector3d& p) const {
  int i, j;
  if (!index_of(p, &i, &j)) return nullptr;
  return &lines_[static_cast<size_t>(i) * n_ + j].col;
}

double BoneDexels::remaining_mm(const Eigen::Vector3d& p) const {
  int i, j;
  if (!index_of(p, &i, &j)) return 0;
  const Line& line = lines_[static_cast<size_t>(i) * n_ + j];
  double sum = 0;
  for (int m = 0; m < line.count; ++m) sum += line.iv[m].hi - line.iv[m].lo;
  return sum;
}

double BoneDexels::original_thickness_mm(const Eigen::Vector3d& p) const {
  const Column* c = column(p);
  return c && c->bone ? c->z_outer - c->z_inner : 0;
}

Layer BoneDexels::original_layer_at(const Eigen::Vector3d& p) const {
  const Column* c = column(p);
  if (!c) return Layer::kAir;
  return layer_of(*c, (p - spec_.origin_mm).dot(spec_.c));
}

Layer BoneDexels::layer_at(const Eigen::Vector3d& p) const {
  int i, j;
  if (!index_of(p, &i, &j)) return Layer::kAir;
  const Line& line = lines_[static_cast<size_t>(i) * n_ + j];
  const double z = (p - spec_.origin_mm).dot(spec_.c);
  for (int m = 0; m < line.count; ++m)
    if (z >= line.iv[m].lo && z <= line.iv[m].hi) return layer_of(line.col, z);
  return Layer::kAir;
}

}  // namespace cranio::simulation
