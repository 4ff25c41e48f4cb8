#include "storage/blob_store.h"

#include <chrono>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "storage/database.h"
#include "util/hash.h"

namespace cranio::storage {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail_errno(const std::string& what, const fs::path& p) {
  throw StorageError(what + " " + p.string() + ": " + std::strerror(errno));
}

void write_all(int fd, std::string_view bytes, const fs::path& p) {
  const char* data = bytes.data();
  size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail_errno("write", p);
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
}

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) fail_errno("open folder", dir);
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) fail_errno("fsync folder", dir);
}

}  // namespace

BlobStore::BlobStore(fs::path root) : root_(std::move(root)) {
  std::error_code ec;
  fs::create_directories(root_ / "tmp", ec);
  if (ec) throw StorageError("cannot create blob folder " + root_.string() + ": " + ec.message());
  // Leftovers of writes interrupted by a crash: never renamed, so never referenced. Only old
  // ones: a fleet's craniods share this folder, and another may be writing right now.
  const auto before = fs::file_time_type::clock::now() - std::chrono::hours(1);
  for (const auto& entry : fs::directory_iterator(root_ / "tmp", ec)) {
    std::error_code e;
    if (fs::last_write_time(entry.path(), e) < before && !e) fs::remove(entry.path(), e);
  }
}

bool BlobStore::is_valid_hash(std::string_view hash) {
  if (hash.size() != 64) return false;
  for (char c : hash)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

fs::path BlobStore::final_path(std::string_view hash) const {
  return root_ / std::string(hash.substr(0, 2)) / std::string(hash);
}

BlobRef BlobStore::put(std::string_view bytes) {
  BlobRef ref{sha256_hex(bytes), bytes.size(), false};
  const fs::path target = final_path(ref.hash);
  if (fs::exists(target)) return ref;

  const fs::path tmp = root_ / "tmp" / (ref.hash + "." + random_hex(6));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
  if (fd < 0) fail_errno("create", tmp);
  try {
    write_all(fd, bytes, tmp);
    if (::fsync(fd) != 0) fail_errno("fsync", tmp);
  } catch (...) {
    ::close(fd);
    fs::remove(tmp);
    throw;
  }
  ::close(fd);

  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec)
    throw StorageError("cannot create " + target.parent_path().string() + ": " + ec.message());
  if (::rename(tmp.c_str(), target.c_str()) != 0) {
    const int saved = errno;
    fs::remove(tmp, ec);
    errno = saved;
    fail_errno("rename into", target);
  }
  fsync_dir(target.parent_path());
  ref.created = true;
  return ref;
}

bool BlobStore::contains(std::string_view hash) const {
  return is_valid_hash(hash) && fs::exists(final_path(hash));
}

std::optional<fs::path> BlobStore::path_of(std::string_view hash) const {
  if (!contains(hash)) return std::nullopt;
  return final_path(hash);
}

std::string BlobStore::read(std::string_view hash) const {
  const auto p = path_of(hash);
  if (!p) throw StorageError("no blob " + std::string(hash));
  std::ifstream in(*p, std::ios::binary);
  if (!in) fail_errno("open", *p);
  std::ostringstream out;
  out << in.rdbuf();
  return std::move(out).str();
}

}  // namespace cranio::storage
