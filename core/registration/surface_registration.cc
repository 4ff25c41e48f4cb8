#include "registration/surface_registration.h"

#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cstdlib>
#include <random>

namespace cranio::registration {
namespace {

using PointN = pcl::PointNormal;
using CloudN = pcl::PointCloud<PointN>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const Cloud& c) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->reserve(c.size());
  for (const auto& p : c) out->emplace_back(float(p.x()), float(p.y()), float(p.z()));
  return out;
}

// Normals by local PCA. The source (a camera's view) faces its camera at the origin; the
// target (a model surface) faces away from its own centroid — so both point out of the skull.
CloudN::Ptr with_normals(const Cloud& c, double radius_mm, bool face_origin) {
  auto xyz = to_pcl(c);
  // Single-threaded: on two cores shared with the server, OpenMP's spin-waits cost more than
  // the second thread gains (measured with perf: a third of the time in libgomp and the kernel).
  pcl::NormalEstimation<pcl::PointXYZ, PointN> ne;
  ne.setInputCloud(xyz);
  ne.setRadiusSearch(radius_mm);
  auto out = std::make_shared<CloudN>();
  ne.compute(*out);
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  for (const auto& p : xyz->points) centroid += p.getVector3fMap();
  centroid /= float(std::max<size_t>(1, xyz->size()));
  CloudN::Ptr kept = std::make_shared<CloudN>();
  kept->reserve(out->size());
  for (size_t i = 0; i < out->size(); ++i) {
    PointN p = (*out)[i];
    p.x = (*xyz)[i].x, p.y = (*xyz)[i].y, p.z = (*xyz)[i].z;
    if (!std::isfinite(p.normal_x)) continue;  // too few neighbours
    const Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z), q(p.x, p.y, p.z);
    const Eigen::Vector3f out_dir =
        face_origin ? Eigen::Vector3f(-q) : Eigen::Vector3f(q - centroid);
    if (n.dot(out_dir) < 0) p.normal_x = -n.x(), p.normal_y = -n.y(), p.normal_z = -n.z();
    kept->push_back(p);
  }
  return kept;
}

Eigen::Isometry3d to_iso(const Eigen::Matrix4f& m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Matrix4d d = m.cast<double>();
  // Re-orthonormalise: float round-off over many ICP steps.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(d.topLeftCorner<3, 3>(),
                                        Eigen::ComputeFullU | Eigen::ComputeFullV);
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = d.topRightCorner<3, 1>();
  return T;
}

struct Quality {
  double fitness = 0, rmse_mm = 0;
  std::vector<std::pair<int, int>> inliers;  // source index, target index
};

Quality quality(const CloudN& src, const CloudN& tgt, const pcl::KdTreeFLANN<PointN>& tree,
                const Eigen::Isometry3d& T, double inlier_mm) {
  Quality q;
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  double sum = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    PointN p = src[i];
    p.getVector3fMap() = (T * src[i].getVector3fMap().cast<double>()).cast<float>();
    if (tree.nearestKSearch(p, 1, idx, d2) < 1) continue;
    if (d2[0] <= inlier_mm * inlier_mm) {
      q.inliers.emplace_back(int(i), idx[0]);
      sum += d2[0];
    }
  }
  (void)tgt;
  q.fitness = src.empty() ? 0 : double(q.inliers.size()) / double(src.size());
  q.rmse_mm = q.inliers.empty() ? 0 : std::sqrt(sum / double(q.inliers.size()));
  return q;
}

// quick: one pass of at most 25 iterations from nearby (the TRE restarts).
FineResult fine(const CloudN::Ptr& src, const CloudN::Ptr& tgt, const Eigen::Isometry3d& initial,
                const RegistrationOptions& o, bool quick = false) {
  Eigen::Matrix4f guess = initial.matrix().cast<float>();
  bool converged = true;
  // A wide pass to pull in, then a tight one at the inlier distance.
  std::vector<double> passes = {std::max(3 * o.coarse_voxel_mm, 3 * o.inlier_mm), o.inlier_mm};
  if (quick) passes = {2 * o.inlier_mm};
  const int iterations = quick ? std::min(25, o.icp_iterations) : o.icp_iterations;
  for (const double max_d : passes) {
    CloudN aligned;
    if (o.fine_method == "gicp") {
      pcl::GeneralizedIterativeClosestPoint<PointN, PointN> gicp;
      gicp.setInputSource(src);
      gicp.setInputTarget(tgt);
      gicp.setMaxCorrespondenceDistance(max_d);
      gicp.setMaximumIterations(iterations);
      gicp.setTransformationEpsilon(1e-6);
      gicp.align(aligned, guess);
      converged &= gicp.hasConverged();
      guess = gicp.getFinalTransformation();
    } else {
      pcl::IterativeClosestPointWithNormals<PointN, PointN> icp;
      icp.setInputSource(src);
      icp.setInputTarget(tgt);
      icp.setMaxCorrespondenceDistance(max_d);
      icp.setMaximumIterations(iterations);
      // Stop when a step moves less than ~1 µm / 1 µrad, or the mean squared distance changes
      // by less than 1e-4 mm²: far below what the sensor resolves.
      icp.setTransformationEpsilon(1e-6);
      icp.setEuclideanFitnessEpsilon(1e-4);
      icp.align(aligned, guess);
      converged &= icp.hasConverged();
      guess = icp.getFinalTransformation();
    }
  }
  return {to_iso(guess), converged};
}

CloudN::Ptr downsampled_with_normals(const Cloud& c, double voxel_mm, double normal_radius_mm,
                                     bool face_origin) {
  return with_normals(voxel_downsample(c, voxel_mm), normal_radius_mm, face_origin);
}

void check(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw RegistrationError("invalid_parameter", field + ": " + what, {{"field", field}});
}

}  // namespace

Cloud voxel_downsample(const Cloud& cloud_mm, double voxel_mm) {
  auto in = to_pcl(cloud_mm);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(in);
  grid.setLeafSize(float(voxel_mm), float(voxel_mm), float(voxel_mm));
  pcl::PointCloud<pcl::PointXYZ> out;
  grid.filter(out);
  Cloud c;
  c.reserve(out.size());
  for (const auto& p : out.points) c.emplace_back(p.x, p.y, p.z);
  return c;
}

FineResult plain_pcl_icp(const Cloud& source_mm, const Cloud& target_mm,
                         const Eigen::Isometry3d& initial, int iterations, double max_distance_mm) {
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(to_pcl(source_mm));
  icp.setInputTarget(to_pcl(target_mm));
  icp.setMaximumIterations(iterations);
  icp.setMaxCorrespondenceDistance(max_distance_mm);
  pcl::PointCloud<pcl::PointXYZ> aligned;
  icp.align(aligned, initial.matrix().cast<float>());
  return {to_iso(icp.getFinalTransformation()), icp.hasConverged()};
}

FineResult refine_icp(const Cloud& source_mm, const Cloud& target_mm,
                      const Eigen::Isometry3d& initial, const RegistrationOptions& o) {
  return fine(with_normals(source_mm, o.normal_radius_mm, true),
              with_normals(target_mm, o.normal_radius_mm, false), initial, o);
}

Eigen::Isometry3d restart_pose(const Eigen::Isometry3d& T, const Eigen::Vector3d& point_mm,
                               double mm, double deg, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  Eigen::Isometry3d P = Eigen::Isometry3d::Identity();
  P.linear() = Eigen::AngleAxisd(deg * M_PI / 180, axis).toRotationMatrix();
  P.translation() = mm * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  return Eigen::Translation3d(point_mm) * P * Eigen::Translation3d(-point_mm) * T;
}

PoseUncertainty pose_uncertainty(const std::vector<PlanePair>& pairs,
                                 const Eigen::Vector3d& point_mm) {
  PoseUncertainty u;
  if (pairs.size() < 7) {
    u.tre_covariance_mm = 1e3;
    return u;
  }
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  // Observability: the same normal matrix about the pairs' centroid, rotations scaled by
  // their spread so both halves are in mm. A direction it cannot see (a plane's slide, a
  // sphere's spin) shows as an eigenvalue near zero against the largest.
  Eigen::Matrix<double, 6, 6> Hc = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& pp : pairs) centroid += pp.q_mm;
  centroid /= double(pairs.size());
  double spread_mm2 = 0;
  for (const auto& pp : pairs) spread_mm2 += (pp.q_mm - centroid).squaredNorm();
  const double size_mm = std::sqrt(std::max(1e-12, spread_mm2 / double(pairs.size())));
  double r2 = 0;
  for (const auto& pp : pairs) {
    Eigen::Matrix<double, 6, 1> J;
    J << pp.p_mm.cross(pp.n), pp.n;
    H += J * J.transpose();
    Eigen::Matrix<double, 6, 1> Jc;
    Jc << (pp.p_mm - centroid).cross(pp.n) / size_mm, pp.n;
    Hc += Jc * Jc.transpose();
    const double res = pp.n.dot(pp.p_mm - pp.q_mm);
    r2 += res * res;
  }
  const double sigma2 = r2 / double(pairs.size() - 6);
  const Eigen::Vector3d& x = point_mm;
  Eigen::Matrix<double, 3, 6> A;
  A.rightCols<3>() = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d skew;
  skew << 0, -x.z(), x.y(), x.z(), 0, -x.x(), -x.y(), x.x(), 0;
  A.leftCols<3>() = -skew;  // δx = ω × x + t
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(Hc);
  const double lmax = eig.eigenvalues().maxCoeff();
  u.observability = lmax > 0 ? std::max(0.0, eig.eigenvalues().minCoeff()) / lmax : 0.0;
  u.degenerate = !(u.observability >= kMinObservability);
  // A degenerate H has no inverse; its pseudo-inverse would call the unseen direction exact.
  const Eigen::Matrix<double, 6, 6> cov =
      u.degenerate ? Eigen::Matrix<double, 6, 6>(Eigen::Matrix<double, 6, 6>::Identity() * 1e6)
                   : Eigen::Matrix<double, 6, 6>(sigma2 * H.inverse());
  u.tre_covariance_mm = std::sqrt(std::max(0.0, (A * cov * A.transpose()).trace()));
  return u;
}

std::optional<Eigen::Isometry3d> coarse_given(const RegistrationOptions& o, RegistrationResult* r) {
  if (o.initial) {
    r->coarse_method = "initial";
    return *o.initial;
  }
  if (!o.landmarks.empty()) return coarse_landmarks(o.landmarks, r);
  return std::nullopt;
}

Eigen::Isometry3d coarse_landmarks(const std::vector<LandmarkPair>& landmarks,
                                   RegistrationResult* r) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::Matrix3Xd s(3, landmarks.size()), t(3, landmarks.size());
  for (size_t i = 0; i < landmarks.size(); ++i) {
    s.col(Eigen::Index(i)) = landmarks[i].source_mm;
    t.col(Eigen::Index(i)) = landmarks[i].target_mm;
  }
  T.matrix() = Eigen::umeyama(s, t, false);
  double sum = 0;
  for (size_t i = 0; i < landmarks.size(); ++i)
    sum += (T * landmarks[i].source_mm - landmarks[i].target_mm).squaredNorm();
  r->landmark_rmse_mm = std::sqrt(sum / double(landmarks.size()));
  r->coarse_method = "landmarks";
  return T;
}

Eigen::Isometry3d coarse_fpfh(const Cloud& source_mm, const Cloud& target_mm,
                              const RegistrationOptions& o, RegistrationResult* result) {
  RegistrationResult& r = *result;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  auto src = downsampled_with_normals(source_mm, o.coarse_voxel_mm, o.normal_radius_mm, true);
  auto tgt = downsampled_with_normals(target_mm, o.coarse_voxel_mm, o.normal_radius_mm, false);
  if (src->size() < 10 || tgt->size() < 10)
    throw RegistrationError("registration_failed", "too few points left on the coarse grid (" +
                                                       std::to_string(src->size()) + " / " +
                                                       std::to_string(tgt->size()) +
                                                       "): lower coarse_voxel_mm");
  auto features = [&](const CloudN::Ptr& c) {
    pcl::FPFHEstimation<PointN, PointN, pcl::FPFHSignature33> fe;
    fe.setInputCloud(c);
    fe.setInputNormals(c);
    fe.setRadiusSearch(o.feature_radius_mm);
    auto f = std::make_shared<Features>();
    fe.compute(*f);
    return f;
  };
  const auto fs = features(src), ft = features(tgt);
  pcl::SampleConsensusPrerejective<PointN, PointN, pcl::FPFHSignature33> align;
  align.setInputSource(src);
  align.setSourceFeatures(fs);
  align.setInputTarget(tgt);
  align.setTargetFeatures(ft);
  align.setMaximumIterations(o.ransac_iterations);
  align.setNumberOfSamples(3);
  align.setCorrespondenceRandomness(5);
  align.setSimilarityThreshold(0.85f);
  align.setMaxCorrespondenceDistance(2.0 * o.coarse_voxel_mm);
  align.setInlierFraction(0.25f);
  std::srand(static_cast<unsigned>(o.seed));  // PCL's RANSAC draws with rand()
  CloudN aligned;
  align.align(aligned);
  if (!align.hasConverged())
    throw RegistrationError(
        "registration_failed",
        "no coarse alignment found (FPFH + RANSAC): is the model in view? Give landmarks "
        "or an initial pose");
  T = to_iso(align.getFinalTransformation());
  r.coarse_method = "fpfh_ransac";
  pcl::KdTreeFLANN<PointN> tree;
  tree.setInputCloud(tgt);
  r.coarse_fitness = quality(*src, *tgt, tree, T, 2 * o.coarse_voxel_mm).fitness;
  return T;
}

RegistrationResult register_surface(const Cloud& source_mm, const Cloud& target_mm,
                                    const RegistrationOptions& o) {
  check(o.coarse_voxel_mm > 0 && o.coarse_voxel_mm <= 50, "coarse_voxel_mm", "must be in (0, 50]");
  check(o.fine_voxel_mm > 0 && o.fine_voxel_mm <= o.coarse_voxel_mm, "fine_voxel_mm",
        "must be in (0, coarse_voxel_mm]");
  check(o.inlier_mm > 0 && o.inlier_mm <= 50, "inlier_mm", "must be in (0, 50]");
  check(o.icp_iterations >= 1 && o.icp_iterations <= 1000, "icp_iterations", "must be 1..1000");
  check(o.fine_method == "point_to_plane" || o.fine_method == "gicp", "fine_method",
        "must be \"point_to_plane\" or \"gicp\"");
  check(o.landmarks.empty() || o.landmarks.size() >= 3, "landmarks", "need at least 3 pairs");
  const auto t0 = Clock::now();
  RegistrationResult r;
  r.source_points = source_mm.size();
  r.target_points = target_mm.size();
  r.fine_method = o.fine_method;

  // Coarse.
  const auto given = coarse_given(o, &r);
  const Eigen::Isometry3d T = given ? *given : coarse_fpfh(source_mm, target_mm, o, &r);
  r.coarse_ms = ms_since(t0);

  // Fine, on the part of the model near the coarsely placed cloud (a whole skull or room
  // would only cost time, and a voxel grid over metres of millimetre cells overflows).
  const auto t1 = Clock::now();
  const Cloud source_fine = voxel_downsample(source_mm, o.fine_voxel_mm);
  Eigen::AlignedBox3d box;
  for (const auto& p : source_fine) box.extend(T * p);
  const double margin_mm = std::max(15.0, 3 * o.coarse_voxel_mm);
  box.min() -= Eigen::Vector3d::Constant(margin_mm);
  box.max() += Eigen::Vector3d::Constant(margin_mm);
  Cloud near;
  for (const auto& p : target_mm)
    if (box.contains(p)) near.push_back(p);
  if (near.size() < 50)
    throw RegistrationError("registration_failed",
                            "the coarse alignment puts the cloud where the model has no surface");
  auto src = with_normals(source_fine, o.normal_radius_mm, true);
  auto tgt = downsampled_with_normals(near, o.fine_voxel_mm, o.normal_radius_mm, false);
  r.fine_source_points = src->size();
  r.fine_target_points = tgt->size();
  const FineResult f = fine(src, tgt, T, o);
  r.T_target_source = f.T_target_source;
  r.converged = f.converged;
  r.fine_ms = ms_since(t1);
  pcl::KdTreeFLANN<PointN> tree;
  tree.setInputCloud(tgt);
  const Quality q = quality(*src, *tgt, tree, r.T_target_source, o.inlier_mm);
  r.fitness = q.fitness;
  r.rmse_mm = q.rmse_mm;
  if (q.inliers.size() < 50)
    throw RegistrationError("registration_failed",
                            "the alignment explains only " + std::to_string(q.inliers.size()) +
                                " points of the cloud (fitness " + std::to_string(q.fitness) + ")");

  // TRE at the point of interest: the point-to-plane covariance σ² H⁻¹ carried to the point,
  // plus how far perturbed restarts of the fine stage move it (a flat basin shows there).
  std::vector<PlanePair> pairs;
  pairs.reserve(q.inliers.size());
  for (const auto& [si, ti] : q.inliers) {
    const auto& t = (*tgt)[size_t(ti)];
    pairs.push_back({r.T_target_source * (*src)[size_t(si)].getVector3fMap().cast<double>(),
                     t.getVector3fMap().cast<double>(),
                     Eigen::Vector3d(t.normal_x, t.normal_y, t.normal_z)});
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& pp : pairs) c += pp.q_mm;
  r.tre_point_mm = o.tre_point_mm.value_or(c / double(pairs.size()));
  const PoseUncertainty u = pose_uncertainty(pairs, r.tre_point_mm);
  r.observability = u.observability;
  r.degenerate = u.degenerate;
  r.tre_covariance_mm = u.tre_covariance_mm;
  const Eigen::Vector3d& x = r.tre_point_mm;
  std::mt19937_64 rng(o.seed);
  double spread2 = 0;
  for (int k = 0; k < o.tre_restarts; ++k) {
    const Eigen::Isometry3d start = restart_pose(r.T_target_source, x, 1.0, 1.0, rng);
    const auto again = fine(src, tgt, start, o, true);
    const Eigen::Vector3d moved = again.T_target_source * (r.T_target_source.inverse() * x) - x;
    spread2 += moved.squaredNorm();
  }
  r.tre_spread_mm = o.tre_restarts > 0 ? std::sqrt(spread2 / o.tre_restarts) : 0;
  r.tre_mm = std::hypot(r.tre_covariance_mm, r.tre_spread_mm);
  r.total_ms = ms_since(t0);
  return r;
}

}  // namespace cranio::registration
