#include "phantom/phantom_skull.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

namespace cranio::phantom {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kBumps = 10;
constexpr double kBumpSharpness = 3.0;  // larger = more local; 3 keeps the field smooth

std::vector<Eigen::Vector3d> random_directions(std::mt19937_64& rng, int n) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Vector3d> out;
  while (static_cast<int>(out.size()) < n) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    if (d.norm() > 1e-6) out.push_back(d.normalized());
  }
  return out;
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("phantom: " + what);
}

}  // namespace

PhantomSkull::PhantomSkull(PhantomParams params) : params_(std::move(params)) {
  const auto& p = params_;
  require((p.semi_axes_mm.array() > 30.0).all() && (p.semi_axes_mm.array() < 200.0).all(),
          "semi_axes_mm must each be in (30, 200) mm");
  require(p.thickness_min_mm > 1.0 && p.thickness_min_mm < p.thickness_max_mm &&
              p.thickness_max_mm < 30.0,
          "need 1 < thickness_min_mm < thickness_max_mm < 30");
  require(p.shape_noise_mm >= 0 && p.shape_noise_mm < 10, "shape_noise_mm must be in [0, 10)");
  require(p.thickness_noise_mm >= 0 && p.thickness_noise_mm < 5,
          "thickness_noise_mm must be in [0, 5)");
  require(p.outer_table_mm > 0 && p.inner_table_mm > 0 && p.min_diploe_mm > 0,
          "table and diploë thicknesses must be > 0");
  require(p.rings >= 8 && p.segments >= 8 && p.rings <= 4000 && p.segments <= 8000,
          "rings must be in [8, 4000] and segments in [8, 8000]");
  std::mt19937_64 rng(p.seed);
  std::uniform_real_distribution<double> amp(-1.0, 1.0);
  for (const auto& c : random_directions(rng, kBumps)) shape_bumps_.push_back({c, amp(rng)});
  for (const auto& c : random_directions(rng, kBumps)) thickness_bumps_.push_back({c, amp(rng)});
  require(std::abs(p.thickness_bias_mm) < 5 && p.extra_noise_mm >= 0 && p.extra_noise_mm < 5,
          "thickness_bias_mm must be in (-5, 5) and extra_noise_mm in [0, 5)");
  std::mt19937_64 extra_rng(p.extra_noise_seed);
  for (const auto& c : random_directions(extra_rng, kBumps))
    extra_bumps_.push_back({c, amp(extra_rng)});
}

double PhantomSkull::field(const std::vector<Bump>& bumps, const Eigen::Vector3d& d) const {
  double f = 0;
  for (const auto& b : bumps) f += b.amplitude * std::exp(kBumpSharpness * (d.dot(b.centre) - 1.0));
  return f;
}

double PhantomSkull::outer_radius_mm(const Eigen::Vector3d& direction) const {
  const Eigen::Vector3d d = direction.normalized();
  const Eigen::Vector3d q = d.cwiseQuotient(params_.semi_axes_mm);
  return 1.0 / q.norm() + params_.shape_noise_mm * field(shape_bumps_, d);
}

double PhantomSkull::thickness_mm(const Eigen::Vector3d& direction) const {
  const Eigen::Vector3d d = direction.normalized();
  // Regional weights: soft assignment of the direction to frontal (+x), occipital (-x),
  // temporal (left/right, low) and parietal (top and upper sides).
  const double frontal = std::exp(4.0 * (d.dot(Eigen::Vector3d(0.8, 0, 0.6).normalized()) - 1));
  const double occipital = std::exp(4.0 * (d.dot(Eigen::Vector3d(-0.8, 0, 0.4).normalized()) - 1));
  const double temporal =
      std::exp(4.0 * (std::abs(d.y()) - 1)) * std::exp(-4.0 * std::max(0.0, d.z()));
  const double parietal = std::exp(4.0 * (Eigen::Vector2d(d.y(), d.z()).norm() - 1)) *
                          (0.5 + 0.5 * std::max(0.0, d.z()));
  const double w = frontal + occipital + temporal + parietal + 1e-9;
  const double regional = (frontal * params_.frontal_mm + occipital * params_.occipital_mm +
                           temporal * params_.temporal_mm + parietal * params_.parietal_mm) /
                          w;
  const double t = regional + params_.thickness_noise_mm * field(thickness_bumps_, d);
  const double planned = std::clamp(t, params_.thickness_min_mm, params_.thickness_max_mm);
  // The perturbations act after the clamp: the truth may differ from any plausible plan.
  return std::max(
      1.0, planned + params_.thickness_bias_mm + params_.extra_noise_mm * field(extra_bumps_, d));
}

Layers PhantomSkull::layers(const Eigen::Vector3d& direction) const {
  Layers l;
  l.total_mm = thickness_mm(direction);
  const double tables = params_.outer_table_mm + params_.inner_table_mm;
  // Where the bone is too thin for both median tables plus some diploë, shrink the tables.
  const double k = std::min(1.0, (l.total_mm - params_.min_diploe_mm) / tables);
  l.outer_table_mm = k * params_.outer_table_mm;
  l.inner_table_mm = k * params_.inner_table_mm;
  l.diploe_mm = l.total_mm - l.outer_table_mm - l.inner_table_mm;
  return l;
}

Eigen::Vector3d PhantomSkull::outer_point_mm(const Eigen::Vector3d& direction) const {
  const Eigen::Vector3d d = direction.normalized();
  return outer_radius_mm(d) * d;
}

Eigen::Vector3d PhantomSkull::inner_point_mm(const Eigen::Vector3d& direction) const {
  const Eigen::Vector3d d = direction.normalized();
  return (outer_radius_mm(d) - thickness_mm(d)) * d;
}

geometry::TriangleMesh PhantomSkull::mesh() const {
  geometry::TriangleMesh m;
  const int rings = params_.rings, segments = params_.segments;
  auto direction = [&](int ring, int seg) {
    const double polar = kPi * ring / rings;
    const double azimuth = 2 * kPi * seg / segments;
    return Eigen::Vector3d(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth),
                           std::cos(polar));
  };
  // One surface: north pole, (rings - 1) rings of `segments` vertices, south pole.
  auto add_surface = [&](bool outer) {
    const auto base = static_cast<uint32_t>(m.vertices_mm.size());
    auto point = [&](const Eigen::Vector3d& d) {
      return outer ? outer_point_mm(d) : inner_point_mm(d);
    };
    m.vertices_mm.push_back(point(Eigen::Vector3d::UnitZ()));
    for (int r = 1; r < rings; ++r)
      for (int s = 0; s < segments; ++s) m.vertices_mm.push_back(point(direction(r, s)));
    m.vertices_mm.push_back(point(-Eigen::Vector3d::UnitZ()));
    const uint32_t south = base + 1 + static_cast<uint32_t>((rings - 1) * segments);
    auto at = [&](int r, int s) {
      return base + 1 + static_cast<uint32_t>((r - 1) * segments + (s % segments));
    };
    auto add = [&](uint32_t a, uint32_t b, uint32_t c) {
      // Outer faces outward; inner faces the cavity (reversed winding).
      if (outer)
        m.triangles.push_back({a, b, c});
      else
        m.triangles.push_back({a, c, b});
    };
    for (int s = 0; s < segments; ++s) add(base, at(1, s), at(1, s + 1));
    for (int r = 1; r < rings - 1; ++r)
      for (int s = 0; s < segments; ++s) {
        add(at(r, s), at(r + 1, s), at(r + 1, s + 1));
        add(at(r, s), at(r + 1, s + 1), at(r, s + 1));
      }
    for (int s = 0; s < segments; ++s) add(south, at(rings - 1, s + 1), at(rings - 1, s));
  };
  add_surface(true);
  add_surface(false);
  return m;
}

}  // namespace cranio::phantom
