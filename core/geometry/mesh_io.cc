#include "geometry/mesh_io.h"

#include "geometry/ply_header.h"

#include <assimp/BaseImporter.h>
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

// assimp picks its importer by content, not by the name it is given: the first of its ~60
// importers whose signature check passes reads the file (a PLY file holding "v " can go to
// the OBJ reader). Only the importer of the format the upload is named as stays registered,
// so no other reader ever sees the bytes.
void keep_only_importer(Assimp::Importer& importer, const std::string& extension) {
  Assimp::BaseImporter* keep = importer.GetImporter(extension.c_str());
  if (keep == nullptr) throw MeshIoError("assimp has no reader for ." + extension);
  for (size_t i = importer.GetImporterCount(); i-- > 0;) {
    Assimp::BaseImporter* other = importer.GetImporter(i);
    if (other == keep) continue;
    importer.UnregisterLoader(other);
    delete other;  // UnregisterLoader hands ownership back (assimp deletes only what it holds)
  }
}

// Every face has at least one index and each names a vertex of its mesh.
void check_faces(const aiScene& scene) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh& am = *scene.mMeshes[m];
    for (unsigned f = 0; f < am.mNumFaces; ++f) {
      const aiFace& face = am.mFaces[f];
      if (face.mNumIndices == 0 || face.mIndices == nullptr)
        throw MeshIoError("face " + std::to_string(f) + " has no vertex indices");
      for (unsigned k = 0; k < face.mNumIndices; ++k)
        if (face.mIndices[k] >= am.mNumVertices)
          throw MeshIoError("face " + std::to_string(f) + " names vertex " +
                            std::to_string(face.mIndices[k]) + " of " +
                            std::to_string(am.mNumVertices));
    }
  }
}

}  // namespace

TriangleMesh read_mesh(std::string_view bytes, MeshFormat format) {
  if (bytes.empty()) throw MeshIoError("the file is empty");
  // (Only the named format's reader runs, so a binary STL whose free-text header starts
  // with "ply" is an STL.)
  if (format == MeshFormat::kPly) try {
      // assimp trusts the header: it sized arrays by counts a 1 KB file declared (10⁹
      // vertices: 70 s, 11.7 GB) and never returned on a header that was not PLY.
      parse_ply_header(bytes);
    } catch (const PlyHeaderError& e) {
      throw MeshIoError(e.what());
    }
  Assimp::Importer importer;
  keep_only_importer(importer, std::string(mesh_format_name(format)));
  // Only geometry matters; skipping normals, UVs and materials keeps big CT meshes cheap.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS,
                              aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                  aiComponent_COLORS | aiComponent_TEXCOORDS |
                                  aiComponent_MATERIALS | aiComponent_TEXTURES);
  // Read first, check every face, then post-process: a face with no indices passed assimp's
  // own ValidateDataStructure and aborted the process in Triangulate's assert (found by
  // fuzz_model_import; fuzz/regressions).
  const std::string hint(mesh_format_name(format));
  const aiScene* scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(),
                                                     aiProcess_ValidateDataStructure, hint.c_str());
  if (scene == nullptr)
    throw MeshIoError("cannot parse the file as " + hint + ": " + importer.GetErrorString());
  check_faces(*scene);
  scene = importer.ApplyPostProcessing(aiProcess_RemoveComponent | aiProcess_Triangulate |
                                       aiProcess_JoinIdenticalVertices |
                                       aiProcess_PreTransformVertices);
  if (scene == nullptr)
    throw MeshIoError("cannot process the file as " + hint + ": " + importer.GetErrorString());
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
