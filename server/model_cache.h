// Recently used model meshes, ready to hand to a planner plugin as flat arrays. Parsing a
// 1M-triangle mesh costs far more than planning on it, so the last few stay in memory.
#pragma once

#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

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

 private:
  storage::BlobStore& blobs_;
  size_t capacity_;
  std::mutex mutex_;
  std::list<std::pair<std::string, std::shared_ptr<const FlatMesh>>> entries_;  // newest first
};

}  // namespace cranio::server
