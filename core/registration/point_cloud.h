// Point clouds as registration takes them: millimetres, finite points only. Reading goes
// through PCL's PCD and PLY readers; the unit is stated by the caller (depth cameras and PCL
// write metres, CT-derived clouds are often millimetres).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/triangle_mesh.h"
#include "util/coded_error.h"

namespace cranio::registration {

using Cloud = std::vector<Eigen::Vector3d>;

class RegistrationError : public CodedError {
 public:
  using CodedError::CodedError;
};

enum class CloudFormat { kPcd, kPly };
enum class CloudUnit { kMetre, kMillimetre };

// "pcd" / "ply" from the file's first bytes; throws RegistrationError("bad_cloud", …).
CloudFormat sniff_format(std::string_view bytes);
CloudUnit parse_unit(const std::string& unit);  // "m" | "mm"; throws ("invalid_parameter")

// Parses PCD (ascii, binary, binary_compressed) or PLY bytes, drops non-finite points and
// scales to mm. `scratch_dir` holds a temporary file (PCL reads files). Throws
// RegistrationError("bad_cloud", …) naming what is wrong.
Cloud read_cloud(std::string_view bytes, CloudUnit unit, const std::filesystem::path& scratch_dir);
Cloud read_cloud_file(const std::filesystem::path& file, CloudUnit unit);
// Binary PCD in metres or millimetres (the simulated camera writes what a real one would).
void write_pcd(const std::filesystem::path& file, const Cloud& cloud_mm, CloudUnit unit);

// Points spread uniformly over the surface, about `spacing_mm` apart (seeded).
Cloud sample_surface(const geometry::TriangleMesh& mesh, double spacing_mm, uint64_t seed);

}  // namespace cranio::registration
