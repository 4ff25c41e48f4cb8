// Recently used model meshes, ready to hand to a planner plugin as flat arrays. Parsing a
// 1M-triangle mesh costs far more than planning on it, so the last few stay in memory.
#pragma once

#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "geometry/ct_import.h"
#include "registration/surface_model.h"
#include "storage/blob_store.h"

namespace cranio::server {

struct FlatMesh {
  std::vector<double> vertices_mm;  // 3 per vertex
  std::vector<uint32_t> triangles;  // 3 per triangle
};

class ModelCache {
 public:
  ModelCache(storage::BlobStore& blobs, size_t capacity) : blobs_(blobs), capacity_(capacity) {}
  // The mesh stored (as binary STL) under `mesh_hash`. Throws on a missing or corrupt blob.
  std::shared_ptr<const FlatMesh> get(const std::string& mesh_hash);
  // The model's surface for registration (samples 1 mm apart with their triangles' normals and
  // a k-d tree), built on first use and kept as long as the mesh is: a registration used to
  // resample the mesh and rebuild PCL's tree and normals on every request.
  std::shared_ptr<const registration::SurfaceModel> surface(const std::string& mesh_hash);
  // The voxels of a CT model's source file (stored under `source_hash`, uploaded as
  // `file_name`; `series_uid` the DICOM series chosen at upload, if any): what a simulator
  // mills. The last two stay in memory (a head CT is tens of MB).
  // Throws geometry::ImportError or storage::StorageError.
  // The bone thickness (mm, NaN where none; geometry/thickness_map.h) at each corner of each
  // triangle of the mesh under `mesh_hash`, in the order of its STL (3 per triangle): what
  // the UI colours the skull with. Kept as long as the mesh is; seconds for a CT's mesh.
  std::shared_ptr<const std::vector<float>> thickness(const std::string& mesh_hash);
  std::shared_ptr<const geometry::ScalarVolume> volume(const std::string& source_hash,
                                                       const std::string& file_name,
                                                       const std::string& series_uid = "");

 private:
  storage::BlobStore& blobs_;
  size_t capacity_;
  std::mutex mutex_;
  // Held while a volume or a thickness map is built (seconds, hundreds of MB): concurrent
  // requests wait for the one build instead of each making its own. Never held with mutex_
  // taken first.
  std::mutex build_mutex_;
  std::list<std::pair<std::string, std::shared_ptr<const FlatMesh>>> entries_;  // newest first
  std::list<std::pair<std::string, std::shared_ptr<const registration::SurfaceModel>>> surfaces_;
  std::list<std::pair<std::string, std::shared_ptr<const geometry::ScalarVolume>>> volumes_;
  std::list<std::pair<std::string, std::shared_ptr<const std::vector<float>>>> thickness_;
};

}  // namespace cranio::server
