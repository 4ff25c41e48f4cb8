#include "registration/nearest_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "registration/point_cloud.h"

namespace cranio::registration {

NearestGrid::NearestGrid(const std::vector<Eigen::Vector3f>& points, float cell_mm, float band_mm,
                         const std::vector<uint32_t>* ids)
    : cell_mm_(cell_mm), inv_cell_(1.0f / cell_mm), band_mm_(band_mm) {
  if (!(cell_mm > 0) || !(band_mm > cell_mm))
    throw std::invalid_argument("NearestGrid: 0 < cell_mm < band_mm");
  if (points.empty()) throw std::invalid_argument("NearestGrid: no points");
  if (ids && ids->size() != points.size())
    throw std::invalid_argument("NearestGrid: one id per point");
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const float margin = band_mm + cell_mm;
  origin_ = lo - Eigen::Vector3f::Constant(margin);
  const Eigen::Vector3f extent = (hi - lo + Eigen::Vector3f::Constant(2 * margin)) * inv_cell_;
  // The block table covers the bounding box: 2^24 blocks (64 MB) hold a 2 m cube at 1 mm cells,
  // far more than a head; a model beyond that (or with a stray vertex kilometres off) is refused.
  const double blocks = std::ceil(double(extent.x()) / 8 + 1) *
                        std::ceil(double(extent.y()) / 8 + 1) *
                        std::ceil(double(extent.z()) / 8 + 1);
  if (!(blocks <= double(1u << 24)))
    throw RegistrationError("registration_failed",
                            "the model spans " + std::to_string(int64_t((hi - lo).maxCoeff())) +
                                " mm: too large to register against (a head is ~200 mm)");
  blocks_x_ = uint32_t(std::ceil(extent.x() / 8)) + 1;
  blocks_y_ = uint32_t(std::ceil(extent.y() / 8)) + 1;
  blocks_z_ = uint32_t(std::ceil(extent.z() / 8)) + 1;
  limit_x_ = float(8 * blocks_x_), limit_y_ = float(8 * blocks_y_), limit_z_ = float(8 * blocks_z_);
  block_of_.assign(size_t(blocks_x_) * blocks_y_ * blocks_z_, -1);
  std::vector<float> best_d2;  // per cell, while building
  const float band2 = band_mm * band_mm;
  const int reach = int(std::ceil(band_mm * inv_cell_));
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f g = (points[i] - origin_) * inv_cell_;
    const int cx = int(g.x()), cy = int(g.y()), cz = int(g.z());
    for (int z = cz - reach; z <= cz + reach; ++z)
      for (int y = cy - reach; y <= cy + reach; ++y)
        for (int x = cx - reach; x <= cx + reach; ++x) {
          const Eigen::Vector3f centre =
              origin_ +
              cell_mm * Eigen::Vector3f(float(x) + 0.5f, float(y) + 0.5f, float(z) + 0.5f);
          const float d2 = (centre - points[i]).squaredNorm();
          if (d2 > band2) continue;
          const size_t block =
              (size_t(z >> 3) * blocks_y_ + size_t(y >> 3)) * blocks_x_ + size_t(x >> 3);
          int32_t& b = block_of_[block];
          if (b < 0) {
            b = int32_t(cells_.size() / 512);
            cells_.resize(cells_.size() + 512, kNone);
            best_d2.resize(cells_.size(), std::numeric_limits<float>::infinity());
          }
          const size_t cell = size_t(b) * 512 + size_t((z & 7) << 6 | (y & 7) << 3 | (x & 7));
          if (d2 < best_d2[cell]) best_d2[cell] = d2, cells_[cell] = ids ? (*ids)[i] : uint32_t(i);
        }
  }
}

}  // namespace cranio::registration
