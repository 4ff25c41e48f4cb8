// Mesh files in and out. Reading goes through assimp (STL binary/ASCII, OBJ, PLY); writing a
// binary STL is done here because it is 50 bytes per triangle and nothing more.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include "geometry/triangle_mesh.h"

namespace cranio::geometry {

class MeshIoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class MeshFormat { kStl, kObj, kPly };

// From a file name's extension or a media type ("model/stl", "model/obj", "application/ply").
bool mesh_format_from_name(std::string_view name, MeshFormat* out);
bool mesh_format_from_media_type(std::string_view media_type, MeshFormat* out);
std::string_view mesh_format_name(MeshFormat format);

// Parses `bytes`; identical vertices are merged so topology statistics are meaningful.
// Coordinates are taken as they are (units are the caller's business). Throws MeshIoError.
TriangleMesh read_mesh(std::string_view bytes, MeshFormat format);

std::string write_binary_stl(const TriangleMesh& mesh);

}  // namespace cranio::geometry
