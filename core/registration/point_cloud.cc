#include "registration/point_cloud.h"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <random>

namespace cranio::registration {

CloudFormat sniff_format(std::string_view bytes) {
  if (bytes.substr(0, 3) == "ply") return CloudFormat::kPly;
  // A PCD starts with comments or its VERSION / FIELDS header.
  const std::string_view head = bytes.substr(0, 512);
  if (head.find("FIELDS") != std::string_view::npos && head.find("DATA") != std::string_view::npos)
    return CloudFormat::kPcd;
  throw RegistrationError("bad_cloud", "the point cloud is neither PCD nor PLY (no header found)");
}

CloudUnit parse_unit(const std::string& unit) {
  if (unit == "m") return CloudUnit::kMetre;
  if (unit == "mm") return CloudUnit::kMillimetre;
  throw RegistrationError("invalid_parameter", "unit: must be \"m\" or \"mm\"", {{"field", "unit"}});
}

namespace {

Cloud to_mm(const pcl::PointCloud<pcl::PointXYZ>& in, CloudUnit unit) {
  const double scale = unit == CloudUnit::kMetre ? 1000.0 : 1.0;
  Cloud out;
  out.reserve(in.size());
  for (const auto& p : in.points)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      out.emplace_back(scale * p.x, scale * p.y, scale * p.z);
  return out;
}

}  // namespace

Cloud read_cloud_file(const std::filesystem::path& file, CloudUnit unit) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RegistrationError("bad_cloud", "cannot read " + file.string());
  std::string head(512, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  const CloudFormat format = sniff_format(head);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  // PCL prints its own complaints to stderr; the caller gets ours.
  const int rc = format == CloudFormat::kPcd ? pcl::io::loadPCDFile(file.string(), cloud)
                                             : pcl::io::loadPLYFile(file.string(), cloud);
  if (rc < 0)
    throw RegistrationError("bad_cloud", std::string("the ") +
                                             (format == CloudFormat::kPcd ? "PCD" : "PLY") +
                                             " file could not be parsed (PCL error " +
                                             std::to_string(rc) + ")");
  Cloud out = to_mm(cloud, unit);
  if (out.size() < 100)
    throw RegistrationError("bad_cloud", "the cloud has " + std::to_string(out.size()) +
                                             " finite points; registration needs at least 100");
  return out;
}

Cloud read_cloud(std::string_view bytes, CloudUnit unit, const std::filesystem::path& scratch_dir) {
  static std::atomic<uint64_t> counter{0};
  std::filesystem::create_directories(scratch_dir);
  const auto file = scratch_dir / ("cloud-" + std::to_string(::getpid()) + "-" +
                                   std::to_string(counter++) + ".tmp");
  {
    std::ofstream out(file, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw RegistrationError("io_error", "cannot write a scratch file for the cloud");
  }
  struct Remove {
    std::filesystem::path f;
    ~Remove() {
      std::error_code ec;
      std::filesystem::remove(f, ec);
    }
  } remove{file};
  return read_cloud_file(file, unit);
}

void write_pcd(const std::filesystem::path& file, const Cloud& cloud_mm, CloudUnit unit) {
  const double scale = unit == CloudUnit::kMetre ? 1e-3 : 1.0;
  pcl::PointCloud<pcl::PointXYZ> c;
  c.reserve(cloud_mm.size());
  for (const auto& p : cloud_mm)
    c.emplace_back(float(scale * p.x()), float(scale * p.y()), float(scale * p.z()));
  if (pcl::io::savePCDFileBinary(file.string(), c) < 0)
    throw RegistrationError("io_error", "cannot write " + file.string());
}

Cloud sample_surface(const geometry::TriangleMesh& mesh, double spacing_mm, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double per_mm2 = 1.0 / (spacing_mm * spacing_mm);
  Cloud out;
  double carry = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d &a = mesh.vertices_mm[t[0]], &b = mesh.vertices_mm[t[1]],
                          &c = mesh.vertices_mm[t[2]];
    carry += 0.5 * (b - a).cross(c - a).norm() * per_mm2;
    for (; carry >= 1; carry -= 1) {
      double r1 = u(rng), r2 = u(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      out.push_back(a + r1 * (b - a) + r2 * (c - a));
    }
  }
  return out;
}

}  // namespace cranio::registration
