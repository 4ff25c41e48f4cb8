// The model side of registration, built once per model and reused by every request: surface
// points about `spacing_mm` apart with the normal of the triangle each lies on, and a k-d tree
// over them (nanoflann). The route used to resample the mesh, estimate normals by PCA and
// build PCL's tree on every request (and twice more per TRE restart).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "geometry/triangle_mesh.h"
#include "registration/nearest_grid.h"
#include "registration/point_cloud.h"

namespace cranio::registration {

class SurfaceModel {
 public:
  // Area-weighted samples of the mesh (seeded), each with its triangle's unit normal. At most
  // kMaxSamples (RegistrationError beyond: a model in the wrong unit).
  static constexpr double kMaxSamples = 20e6;
  static std::shared_ptr<const SurfaceModel> from_mesh(const geometry::TriangleMesh& mesh,
                                                       double spacing_mm, uint64_t seed = 1);
  // Points without a mesh: normals by PCA over the `k` nearest neighbours.
  static std::shared_ptr<const SurfaceModel> from_points(const Cloud& points_mm, int k = 12);
  ~SurfaceModel();
  SurfaceModel(const SurfaceModel&) = delete;
  SurfaceModel& operator=(const SurfaceModel&) = delete;

  size_t size() const { return points_.size(); }
  const Eigen::Vector3f& point(size_t i) const { return points_[i]; }
  const Eigen::Vector3f& normal(size_t i) const { return normals_[i]; }
  const std::vector<Eigen::Vector3f>& points() const { return points_; }
  // The nearest model point to `q_mm` within `max_mm`; false if there is none. With eps > 0
  // a point at most (1 + eps) times as far as the nearest (a faster search).
  bool nearest(const Eigen::Vector3f& q_mm, float max_mm, uint32_t* index, float* d2_mm2,
               float eps = 0) const;
  // The same through a closest-point grid (nearest_grid.h): a model point within a cell's
  // half-diagonal of the nearest, in O(1). Distances up to 3 mm use 1 mm cells over all the
  // points, up to 24 mm 3 mm cells over every ninth; farther, the k-d tree. The grids are built
  // on first use (0.9 s for both on the real skull), once, by whichever thread needs them first.
  bool nearest_approx(const Eigen::Vector3f& q_mm, float max_mm, uint32_t* index,
                      float* d2_mm2) const;
  static constexpr float kFineReachMm = 3.0f, kCoarseReachMm = 24.0f;
  // Builds both grids now (craniod's model cache does it before it shares the model).
  void build_grids() const {
    fine_grid();
    coarse_grid();
  }
  // Indices of the `k` nearest model points (fewer if the model is smaller).
  size_t knn(const Eigen::Vector3f& q_mm, size_t k, uint32_t* indices, float* d2_mm2) const;
  size_t memory_bytes() const;

 private:
  SurfaceModel(std::vector<Eigen::Vector3f> points, std::vector<Eigen::Vector3f> normals);
  struct Tree;
  std::vector<Eigen::Vector3f> points_, normals_;
  std::unique_ptr<Tree> tree_;
  const NearestGrid& fine_grid() const;
  const NearestGrid& coarse_grid() const;
  mutable std::once_flag fine_once_, coarse_once_;
  mutable std::unique_ptr<NearestGrid> fine_grid_, coarse_grid_;
};

}  // namespace cranio::registration
