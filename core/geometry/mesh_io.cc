#include "geometry/mesh_io.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cstring>
#include <sstream>

namespace cranio::geometry {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (auto& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

}  // namespace

bool mesh_format_from_name(std::string_view name, MeshFormat* out) {
  const std::string n = lower(name);
  auto ends = [&](std::string_view ext) {
    return n.size() >= ext.size() && n.compare(n.size() - ext.size(), ext.size(), ext) == 0;
  };
  if (ends(".stl"))
    *out = MeshFormat::kStl;
  else if (ends(".obj"))
    *out = MeshFormat::kObj;
  else if (ends(".ply"))
    *out = MeshFormat::kPly;
  else
    return false;
  return true;
}

bool mesh_format_from_media_type(std::string_view media_type, MeshFormat* out) {
  std::string m = lower(media_type.substr(0, media_type.find(';')));
  while (!m.empty() && m.back() == ' ') m.pop_back();
  if (m == "model/stl" || m == "application/sla" || m == "application/vnd.ms-pki.stl" ||
      m == "model/x.stl-binary" || m == "model/x.stl-ascii")
    *out = MeshFormat::kStl;
  else if (m == "model/obj" || m == "text/x-obj" || m == "application/x-tgif")
    *out = MeshFormat::kObj;
  else if (m == "application/ply" || m == "model/ply" || m == "text/plain+ply")
    *out = MeshFormat::kPly;
  else
    return false;
  return true;
}

std::string_view mesh_format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::kStl:
      return "stl";
    case MeshFormat::kObj:
      return "obj";
    case MeshFormat::kPly:
      return "ply";
  }
  return "stl";
}

namespace {

// Bytes one value of a PLY property type takes in a binary file.
int ply_type_bytes(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "float" || type == "int32" || type == "uint32" ||
      type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

// assimp sizes its arrays by the counts a PLY header declares: a 1 KB file declaring 10⁹
// vertices took 70 s and 11.7 GB before it failed. Each element needs at least its smallest
// encoding (binary: its properties' sizes, a list's count; ASCII: two characters a
// property), so the declared counts must fit the bytes after the header.
void check_ply_counts(std::string_view bytes) {
  const size_t end = bytes.substr(0, 64 * 1024).find("end_header");
  if (end == std::string_view::npos) return;  // assimp refuses it
  // assimp's header reader never returned on a header with bytes outside printable ASCII
  // before an "end_header" that does not start a line (183 bytes, fuzz_model_import).
  if (end == 0 || bytes[end - 1] != '\n')
    throw MeshIoError("the PLY header's end_header is not on a line of its own");
  for (const char c : bytes.substr(0, end))
    if (!(c == '\n' || c == '\r' || c == '\t' || (c >= 0x20 && c < 0x7f)))
      throw MeshIoError("the PLY header holds a byte that is not printable ASCII");
  std::istringstream lines{std::string(bytes.substr(0, end))};
  bool ascii = false;
  double need = 0, count = 0, per_element = 0;
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string key, a, b;
    words >> key >> a;
    if (key == "format") ascii = a == "ascii";
    if (key == "element") {
      need += count * per_element;
      words >> count;
      per_element = 0;
    }
    if (key == "property")
      per_element += ascii ? 2 : std::max(1, ply_type_bytes(a == "list" ? (words >> b, b) : a));
  }
  need += count * per_element;
  const double have = static_cast<double>(bytes.size() - end);
  if (need > have)
    throw MeshIoError("the PLY header declares elements that need at least " +
                      std::to_string(static_cast<uint64_t>(need)) + " bytes; the file has " +
                      std::to_string(static_cast<uint64_t>(have)) + " after its header");
}

}  // namespace

TriangleMesh read_mesh(std::string_view bytes, MeshFormat format) {
  if (bytes.empty()) throw MeshIoError("the file is empty");
  if (bytes.substr(0, 3) == "ply") check_ply_counts(bytes);
  Assimp::Importer importer;
  // Only geometry matters; skipping normals, UVs and materials keeps big CT meshes cheap.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS,
                              aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                  aiComponent_COLORS | aiComponent_TEXCOORDS |
                                  aiComponent_MATERIALS | aiComponent_TEXTURES);
  const unsigned flags = aiProcess_RemoveComponent | aiProcess_Triangulate |
                         aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices;
  const std::string hint(mesh_format_name(format));
  const aiScene* scene =
      importer.ReadFileFromMemory(bytes.data(), bytes.size(), flags, hint.c_str());
  if (scene == nullptr)
    throw MeshIoError("cannot parse the file as " + hint + ": " + importer.GetErrorString());
  TriangleMesh mesh;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    const auto base = static_cast<uint32_t>(mesh.vertices_mm.size());
    for (unsigned i = 0; i < am->mNumVertices; ++i)
      mesh.vertices_mm.emplace_back(am->mVertices[i].x, am->mVertices[i].y, am->mVertices[i].z);
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines after triangulation
      mesh.triangles.push_back(
          {base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  if (mesh.triangles.empty()) throw MeshIoError("the file holds no triangles");
  for (const auto& p : mesh.vertices_mm)
    if (!p.allFinite()) throw MeshIoError("the file has a vertex that is not a finite number");
  return mesh;
}

std::string write_binary_stl(const TriangleMesh& mesh) {
  std::string out(84 + 50 * mesh.triangles.size(), '\0');
  const char header[] = "binary STL written by Cranio, units mm";
  std::memcpy(out.data(), header, sizeof header - 1);
  const auto count = static_cast<uint32_t>(mesh.triangles.size());
  std::memcpy(out.data() + 80, &count, 4);
  char* p = out.data() + 84;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices_mm[t[0]];
    const Eigen::Vector3d& b = mesh.vertices_mm[t[1]];
    const Eigen::Vector3d& c = mesh.vertices_mm[t[2]];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() > 0) n.normalize();
    float f[12] = {float(n.x()), float(n.y()), float(n.z()), float(a.x()),
                   float(a.y()), float(a.z()), float(b.x()), float(b.y()),
                   float(b.z()), float(c.x()), float(c.y()), float(c.z())};
    std::memcpy(p, f, sizeof f);
    p += 50;  // 48 bytes of floats + 2 bytes attribute count (zero)
  }
  return out;
}

}  // namespace cranio::geometry
