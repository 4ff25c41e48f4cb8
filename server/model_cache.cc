#include "model_cache.h"

#include "geometry/mesh_io.h"
#include "geometry/model_import.h"
#include "geometry/thickness_map.h"

namespace cranio::server {
namespace {

template <class T>
using Lru = std::list<std::pair<std::string, std::shared_ptr<const T>>>;

// The entry under `key`, moved to the front (most recently used); null if absent. The caller
// holds the cache's lock.
template <class T>
std::shared_ptr<const T> lookup(Lru<T>& entries, const std::string& key) {
  for (auto it = entries.begin(); it != entries.end(); ++it)
    if (it->first == key) {
      entries.splice(entries.begin(), entries, it);
      return it->second;
    }
  return nullptr;
}

// Keeps `value` under `key` unless another request built it meanwhile (then that one is
// returned and `value` dropped), evicting the least recently used beyond `capacity`.
template <class T>
std::shared_ptr<const T> remember(Lru<T>& entries, const std::string& key,
                                  std::shared_ptr<const T> value, size_t capacity) {
  if (auto existing = lookup(entries, key)) return existing;
  entries.emplace_front(key, value);
  while (entries.size() > capacity) entries.pop_back();
  return value;
}

// The indexed mesh back from its flat arrays (what the geometry code takes).
geometry::TriangleMesh triangle_mesh(const FlatMesh& flat) {
  geometry::TriangleMesh mesh;
  mesh.vertices_mm.reserve(flat.vertices_mm.size() / 3);
  for (size_t i = 0; i + 2 < flat.vertices_mm.size(); i += 3)
    mesh.vertices_mm.emplace_back(flat.vertices_mm[i], flat.vertices_mm[i + 1],
                                  flat.vertices_mm[i + 2]);
  mesh.triangles.reserve(flat.triangles.size() / 3);
  for (size_t i = 0; i + 2 < flat.triangles.size(); i += 3)
    mesh.triangles.push_back({flat.triangles[i], flat.triangles[i + 1], flat.triangles[i + 2]});
  return mesh;
}

}  // namespace

std::shared_ptr<const FlatMesh> ModelCache::get(const std::string& mesh_hash) {
  {
    std::lock_guard lock(mutex_);
    if (auto cached = lookup(entries_, mesh_hash)) return cached;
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
  return remember<FlatMesh>(entries_, mesh_hash, flat, capacity_);
}

std::shared_ptr<const std::vector<float>> ModelCache::thickness(const std::string& mesh_hash) {
  {
    std::lock_guard lock(mutex_);
    if (auto cached = lookup(thickness_, mesh_hash)) return cached;
  }
  std::lock_guard building(build_mutex_);  // as volume(): one costly build at a time
  {
    std::lock_guard lock(mutex_);
    if (auto cached = lookup(thickness_, mesh_hash)) return cached;
  }
  const std::shared_ptr<const FlatMesh> flat = get(mesh_hash);
  const geometry::TriangleMesh mesh = triangle_mesh(*flat);
  const std::vector<float> per_vertex = geometry::vertex_thickness_mm(mesh);
  auto corners = std::make_shared<std::vector<float>>();
  corners->reserve(flat->triangles.size());
  for (uint32_t v : flat->triangles) corners->push_back(per_vertex[v]);
  std::lock_guard lock(mutex_);
  return remember<std::vector<float>>(thickness_, mesh_hash, corners, capacity_);
}

std::shared_ptr<const registration::SurfaceModel> ModelCache::surface(
    const std::string& mesh_hash) {
  {
    std::lock_guard lock(mutex_);
    if (auto cached = lookup(surfaces_, mesh_hash)) return cached;
  }
  const auto flat = get(mesh_hash);
  const geometry::TriangleMesh mesh = triangle_mesh(*flat);
  // Built outside the lock (it takes a second and would stall every other model's requests);
  // two requests for a new model may both build it, and remember() keeps the first.
  auto model = registration::SurfaceModel::from_mesh(mesh, 1.0, 1);
  model->build_grids();
  std::lock_guard lock(mutex_);
  return remember<registration::SurfaceModel>(surfaces_, mesh_hash, model, capacity_);
}

std::shared_ptr<const geometry::ScalarVolume> ModelCache::volume(const std::string& source_hash,
                                                                 const std::string& file_name,
                                                                 const std::string& series_uid) {
  const std::string key = series_uid.empty() ? source_hash : source_hash + "/" + series_uid;
  {
    std::lock_guard lock(mutex_);
    if (auto cached = lookup(volumes_, key)) return cached;
  }
  // One build at a time: a burst of requests for a cold CT reads it once, not once each.
  std::lock_guard building(build_mutex_);
  {
    std::lock_guard lock(mutex_);
    if (auto cached = lookup(volumes_, key)) return cached;
  }
  auto v = std::make_shared<const geometry::ScalarVolume>(
      geometry::import_volume(blobs_.read(source_hash), file_name, "", series_uid));
  std::lock_guard lock(mutex_);
  return remember<geometry::ScalarVolume>(volumes_, key, v, 2);
}

}  // namespace cranio::server
