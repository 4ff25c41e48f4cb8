// A closest-point lookup in O(1): space cut into cubic cells, each cell within `band_mm` of
// the points holding the index of the point nearest the cell's centre (computed once, by
// splatting every point into the cells around it). A query returns that point: not always
// the exact nearest of the query, but one within a cell's half-diagonal of it — on a surface
// sampled finer than the cell, a point whose tangent plane gives the same point-to-plane
// residual to a few µm. What ICP's correspondence search needs thousands of times a step;
// a k-d tree answers it in ≈ 1.3 µs, this in a few cache misses.
//
// Cells live in 8×8×8 blocks allocated only where the band reaches, so memory follows the
// surface's area × band, not its bounding box.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace cranio::registration {

class NearestGrid {
 public:
  // A cell stores ids[i] for point i (i itself without ids).
  NearestGrid(const std::vector<Eigen::Vector3f>& points, float cell_mm, float band_mm,
              const std::vector<uint32_t>* ids = nullptr);

  static constexpr uint32_t kNone = 0xffffffffu;
  // The index stored for q's cell, or kNone outside the band.
  uint32_t lookup(const Eigen::Vector3f& q_mm) const {
    const Eigen::Vector3f g = (q_mm - origin_) * inv_cell_;
    // In float first: casting a value beyond uint32's range (or NaN) is undefined.
    if (!(g.x() >= 0 && g.y() >= 0 && g.z() >= 0 && g.x() < limit_x_ && g.y() < limit_y_ &&
          g.z() < limit_z_))
      return kNone;
    const auto x = static_cast<uint32_t>(g.x()), y = static_cast<uint32_t>(g.y()),
               z = static_cast<uint32_t>(g.z());
    const uint32_t bx = x >> 3, by = y >> 3, bz = z >> 3;
    if (bx >= blocks_x_ || by >= blocks_y_ || bz >= blocks_z_) return kNone;
    const int32_t b = block_of_[(size_t(bz) * blocks_y_ + by) * blocks_x_ + bx];
    if (b < 0) return kNone;
    return cells_[size_t(b) * 512 + ((z & 7) << 6 | (y & 7) << 3 | (x & 7))];
  }
  float cell_mm() const { return cell_mm_; }
  float band_mm() const { return band_mm_; }
  // The farthest query distance answered without loss: a point within this of q has its
  // cell's centre within the band.
  float reach_mm() const { return band_mm_ - 0.8661f * cell_mm_; }
  size_t memory_bytes() const {
    return cells_.size() * sizeof(uint32_t) + block_of_.size() * sizeof(int32_t);
  }

 private:
  float cell_mm_, inv_cell_, band_mm_;
  Eigen::Vector3f origin_;
  uint32_t blocks_x_ = 0, blocks_y_ = 0, blocks_z_ = 0;
  float limit_x_ = 0, limit_y_ = 0, limit_z_ = 0;  // 8 × blocks per axis, as floats
  std::vector<int32_t> block_of_;  // block table over the bounding box: −1 or a block index
  std::vector<uint32_t> cells_;    // 512 per allocated block
};

}  // namespace cranio::registration
