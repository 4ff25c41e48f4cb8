// OpenIGTLink messages packed by the library (header, body and CRC-64), ready to be written to
// a socket. Coordinates arrive in the model frame (DICOM LPS, mm) and leave in RAS, the frame
// 3D Slicer's scene is in: x and y negated.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cranio::server::igtl_messages {

using Bytes = std::shared_ptr<const std::vector<uint8_t>>;

// A pose in the LPS world (tool frame → LPS) as a pose in the RAS world (tool frame → RAS):
// F · T with F = diag(−1, −1, 1); the tool frame itself is kept.
Eigen::Isometry3d lps_to_ras(const Eigen::Isometry3d& T_world_lps_tool);

// TRANSFORM `device`: the pose T (model frame, LPS), time-stamped now.
Bytes transform(const std::string& device, const Eigen::Isometry3d& T_lps);
// POLYDATA `device`: one polyline through the points (model frame, LPS).
Bytes polyline(const std::string& device, const std::vector<Eigen::Vector3d>& points_lps);
// STATUS `device`: igtl status code, the state as the status string, the reason as the
// error name (cut to the protocol's 19 characters; the STRING event carries it whole).
Bytes status(const std::string& device, int code, const std::string& state,
             const std::string& reason);
// STRING `device`, UTF-8 (MIBenum 106).
Bytes text(const std::string& device, const std::string& utf8);

// The STATUS code for a session state: OK, PANICK for an e-stop, UNKNOWN_ERROR for a fault.
int status_code(const std::string& state, const std::string& reason);

}  // namespace cranio::server::igtl_messages
