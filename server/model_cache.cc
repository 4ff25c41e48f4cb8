#include "model_cache.h"

#include "geometry/mesh_io.h"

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

}  // namespace cranio::server
