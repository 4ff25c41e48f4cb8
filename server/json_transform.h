// 4x4 rigid transforms in request and response bodies: row-major arrays of four rows, mm.
// One reader for every route, so every refusal names the field the same way.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "http/types.h"

namespace cranio::server {

// ApiError 422 validation_failed naming `field` unless `j` is a rigid transform.
Eigen::Isometry3d rigid_from_json(const json& j, const std::string& field);
json rigid_to_json(const Eigen::Isometry3d& T);

}  // namespace cranio::server
