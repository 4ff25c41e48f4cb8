// Serves the UI from one folder. Refuses any path that could leave it: ".." segments,
// backslashes, and symlinks that resolve outside the root.
#pragma once

#include <filesystem>

#include "http/types.h"

namespace cranio::server {

class StaticFiles {
 public:
  explicit StaticFiles(std::filesystem::path root);

  bool enabled() const { return !root_.empty(); }
  // `path` is the decoded request path. GET and HEAD only; throws ApiError otherwise.
  Response serve(const Request& req, const std::string& path) const;

  static std::string_view mime_type(const std::filesystem::path& file);

 private:
  std::filesystem::path root_;  // canonical
};

}  // namespace cranio::server
