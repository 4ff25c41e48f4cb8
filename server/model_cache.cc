#include "model_cache.h"

#include "geometry/mesh_io.h"
#include "geometry/model_import.h"

namespace cranio::server {

std::shared_ptr<const FlatMesh> ModelCache::get(const std::string& mesh_hash) {
  {
    std::lock_guard lock(mutex_);
    for (auto it = entries_.begin(); it != entries_.end(); ++it)
      if (it->first == mesh_hash) {
        entries_.splice(entries_.begin(), entries_, it);
        return it->second;
      }
  }
  // Parse outside the lock: other requests keep using the cache meanwhile.
  const auto mesh = geometry::read_mesh(blobs_.read(mesh_hash), geometry::MeshFormat::kStl);
  auto flat = std::make_shared<FlatMesh>();
  flat->vertices_mm.reserve(3 * mesh.vertices_mm.size());
  for (const auto& p : mesh.vertices_mm)
    flat->vertices_mm.insert(flat->vertices_mm.end(), {p.x(), p.y(), p.z()});
  flat->triangles.reserve(3 * mesh.triangles.size());
  for (const auto& t : mesh.triangles)
    flat->triangles.insert(flat->triangles.end(), t.begin(), t.end());
  std::lock_guard lock(mutex_);
  entries_.emplace_front(mesh_hash, flat);
  while (entries_.size() > capacity_) entries_.pop_back();
  return flat;
}

std::shared_ptr<const registration::SurfaceModel> ModelCache::surface(
    const std::string& mesh_hash) {
  {
    std::lock_guard lock(mutex_);
    for (auto it = surfaces_.begin(); it != surfaces_.end(); ++it)
      if (it->first == mesh_hash) {
        surfaces_.splice(surfaces_.begin(), surfaces_, it);
        return it->second;
      }
  }
  const auto flat = get(mesh_hash);
  geometry::TriangleMesh mesh;
  mesh.vertices_mm.reserve(flat->vertices_mm.size() / 3);
  for (size_t i = 0; i + 2 < flat->vertices_mm.size(); i += 3)
    mesh.vertices_mm.emplace_back(flat->vertices_mm[i], flat->vertices_mm[i + 1],
                                  flat->vertices_mm[i + 2]);
  mesh.triangles.reserve(flat->triangles.size() / 3);
  for (size_t i = 0; i + 2 < flat->triangles.size(); i += 3)
    mesh.triangles.push_back({flat->triangles[i], flat->triangles[i + 1], flat->triangles[i + 2]});
  // Two requests for a new model may both build it; the second's is dropped. Building under
  // the lock would stall every other model's requests for the build's second.
  auto model = registration::SurfaceModel::from_mesh(mesh, 1.0, 1);
  model->build_grids();
  std::lock_guard lock(mutex_);
  for (const auto& [hash, m] : surfaces_)
    if (hash == mesh_hash) return m;
  surfaces_.emplace_front(mesh_hash, model);
  while (surfaces_.size() > capacity_) surfaces_.pop_back();
  return model;
}

std::shared_ptr<const geometry::ScalarVolume> ModelCache::volume(const std::string& source_hash,
                                                                 const std::string& file_name) {
  {
    std::lock_guard lock(mutex_);
    for (auto it = volumes_.begin(); it != volumes_.end(); ++it)
      if (it->first == source_hash) {
        volumes_.splice(volumes_.begin(), volumes_, it);
        return it->second;
      }
  }
  auto v = std::make_shared<const geometry::ScalarVolume>(
      geometry::import_volume(blobs_.read(source_hash), file_name, ""));
  std::lock_guard lock(mutex_);
  volumes_.emplace_front(source_hash, v);
  while (volumes_.size() > 2) volumes_.pop_back();
  return v;
}

}  // namespace cranio::server
