// Content-addressed file store: each blob is a file named by the SHA-256 of its bytes.
//
// Writes are atomic and durable: temp file in the same file system, fsync, rename, fsync of
// the folder. A crash leaves either the whole blob or nothing (stray temp files are removed
// at start-up). Identical content is stored once.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace cranio::storage {

struct BlobRef {
  std::string hash;  // 64 lower-case hex digits
  uint64_t size_bytes = 0;
  bool created = false;  // false when identical content was already stored
};

class BlobStore {
 public:
  // Creates `root` if needed. Throws StorageError if it cannot be written.
  explicit BlobStore(std::filesystem::path root);

  BlobRef put(std::string_view bytes);
  bool contains(std::string_view hash) const;
  // Throws StorageError if absent or unreadable.
  std::string read(std::string_view hash) const;
  // Where the blob lives (for streaming); std::nullopt if absent or the hash is malformed.
  std::optional<std::filesystem::path> path_of(std::string_view hash) const;

  static bool is_valid_hash(std::string_view hash);
  const std::filesystem::path& root() const { return root_; }

 private:
  std::filesystem::path final_path(std::string_view hash) const;
  std::filesystem::path root_;
};

}  // namespace cranio::storage
