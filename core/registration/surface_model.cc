#include "registration/surface_model.h"

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>
#include <random>
#include <stdexcept>

namespace cranio::registration {

// nanoflann reads the points through this adaptor; the tree holds indices only.
struct SurfaceModel::Tree {
  struct Points {
    const std::vector<Eigen::Vector3f>* p;
    size_t kdtree_get_point_count() const { return p->size(); }
    float kdtree_get_pt(size_t i, size_t d) const { return (*p)[i][Eigen::Index(d)]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Points>,
                                                    Points, 3, uint32_t>;
  explicit Tree(const std::vector<Eigen::Vector3f>& points)
      : adaptor{&points}, index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}
  Points adaptor;
  Index index;
};

SurfaceModel::SurfaceModel(std::vector<Eigen::Vector3f> points,
                           std::vector<Eigen::Vector3f> normals)
    : points_(std::move(points)), normals_(std::move(normals)) {
  if (points_.empty()) throw RegistrationError("registration_failed", "the model has no surface");
  tree_ = std::make_unique<Tree>(points_);
}

SurfaceModel::~SurfaceModel() = default;

std::shared_ptr<const SurfaceModel> SurfaceModel::from_mesh(const geometry::TriangleMesh& mesh,
                                                            double spacing_mm, uint64_t seed) {
  if (!(spacing_mm > 0)) throw std::invalid_argument("spacing_mm must be > 0");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double per_mm2 = 1.0 / (spacing_mm * spacing_mm);
  // A head's surfaces are ~10⁵ mm²; a mesh declared in the wrong unit (metres read as
  // millimetres ×1000) would ask for 10¹¹ samples and take the server's memory with it.
  double area_mm2 = 0;
  for (const auto& t : mesh.triangles)
    area_mm2 += 0.5 * (mesh.vertices_mm[t[1]] - mesh.vertices_mm[t[0]])
                          .cross(mesh.vertices_mm[t[2]] - mesh.vertices_mm[t[0]])
                          .norm();
  if (!(area_mm2 * per_mm2 <= kMaxSamples))
    throw RegistrationError(
        "registration_failed",
        "the model's surface is " + std::to_string(int64_t(std::min(area_mm2, 1e18) / 1e6)) +
            " m² (" + std::to_string(int64_t(std::min(area_mm2 * per_mm2, 1e18))) + " samples at " +
            std::to_string(spacing_mm) + " mm): too large to register against " +
            "(a head is ~0.1 m²; is the model's unit right?)");
  std::vector<Eigen::Vector3f> points, normals;
  double carry = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d &a = mesh.vertices_mm[t[0]], &b = mesh.vertices_mm[t[1]],
                          &c = mesh.vertices_mm[t[2]];
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double area2 = cross.norm();
    carry += 0.5 * area2 * per_mm2;
    if (!(area2 > 0)) continue;
    const Eigen::Vector3f n = (cross / area2).cast<float>();
    for (; carry >= 1; carry -= 1) {
      double r1 = u(rng), r2 = u(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      points.push_back((a + r1 * (b - a) + r2 * (c - a)).cast<float>());
      normals.push_back(n);
    }
  }
  return std::shared_ptr<const SurfaceModel>(
      new SurfaceModel(std::move(points), std::move(normals)));
}

std::shared_ptr<const SurfaceModel> SurfaceModel::from_points(const Cloud& points_mm, int k) {
  std::vector<Eigen::Vector3f> points;
  points.reserve(points_mm.size());
  for (const auto& p : points_mm) points.push_back(p.cast<float>());
  // The tree first (over the points), then each normal from its neighbourhood.
  std::shared_ptr<SurfaceModel> m(
      new SurfaceModel(points, std::vector<Eigen::Vector3f>(points.size())));
  std::vector<uint32_t> idx(static_cast<size_t>(std::max(3, k)));
  std::vector<float> d2(idx.size());
  for (size_t i = 0; i < m->points_.size(); ++i) {
    const size_t n = m->knn(m->points_[i], idx.size(), idx.data(), d2.data());
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (size_t j = 0; j < n; ++j) mean += m->points_[idx[j]];
    mean /= float(std::max<size_t>(1, n));
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (size_t j = 0; j < n; ++j) {
      const Eigen::Vector3f d = m->points_[idx[j]] - mean;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eig(cov);
    m->normals_[i] = eig.eigenvectors().col(0).normalized();
  }
  return m;
}

bool SurfaceModel::nearest(const Eigen::Vector3f& q_mm, float max_mm, uint32_t* index,
                           float* d2_mm2, float eps) const {
  nanoflann::KNNResultSet<float, uint32_t> result(1);
  result.init(index, d2_mm2);
  *d2_mm2 = max_mm * max_mm;  // after init: the search prunes beyond it (worstDist)
  tree_->index.findNeighbors(result, q_mm.data(), nanoflann::SearchParams(32, eps));
  return result.size() == 1 && *d2_mm2 <= max_mm * max_mm;
}

const NearestGrid& SurfaceModel::fine_grid() const {
  std::call_once(fine_once_, [this] {
    fine_grid_ = std::make_unique<NearestGrid>(points_, 1.0f, kFineReachMm + 0.87f);
  });
  return *fine_grid_;
}

const NearestGrid& SurfaceModel::coarse_grid() const {
  std::call_once(coarse_once_, [this] {
    // Every ninth sample (≈ 3 mm apart): a 3 mm cell's answer is approximate anyway, and the
    // splatting costs the band's cells per point.
    std::vector<Eigen::Vector3f> some;
    std::vector<uint32_t> ids;
    for (size_t i = 0; i < points_.size(); i += 9) {
      some.push_back(points_[i]);
      ids.push_back(uint32_t(i));
    }
    coarse_grid_ = std::make_unique<NearestGrid>(some, 3.0f, kCoarseReachMm + 2.6f, &ids);
  });
  return *coarse_grid_;
}

bool SurfaceModel::nearest_approx(const Eigen::Vector3f& q_mm, float max_mm, uint32_t* index,
                                  float* d2_mm2) const {
  if (max_mm > kCoarseReachMm) return nearest(q_mm, max_mm, index, d2_mm2);
  const NearestGrid& g = max_mm <= kFineReachMm ? fine_grid() : coarse_grid();
  const uint32_t i = g.lookup(q_mm);
  if (i == NearestGrid::kNone) return false;
  *index = i;
  *d2_mm2 = (points_[i] - q_mm).squaredNorm();
  return *d2_mm2 <= max_mm * max_mm;
}

size_t SurfaceModel::knn(const Eigen::Vector3f& q_mm, size_t k, uint32_t* indices,
                         float* d2_mm2) const {
  return tree_->index.knnSearch(q_mm.data(), k, indices, d2_mm2);
}

size_t SurfaceModel::memory_bytes() const {
  // Without the closest-point grids (built lazily by another thread, perhaps now).
  return 2 * points_.capacity() * sizeof(Eigen::Vector3f) + points_.size() * sizeof(uint32_t) * 2;
}

}  // namespace cranio::registration
