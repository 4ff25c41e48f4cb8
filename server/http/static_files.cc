#include "http/static_files.h"

#include <fstream>
#include <sstream>
#include <unordered_map>

#include "http/router.h"

namespace cranio::server {
namespace fs = std::filesystem;

StaticFiles::StaticFiles(fs::path root) {
  std::error_code ec;
  if (!root.empty()) root_ = fs::canonical(root, ec);
  if (ec) root_.clear();
}

std::string_view StaticFiles::mime_type(const fs::path& file) {
  static const std::unordered_map<std::string, std::string_view> kTypes = {
      {".html", "text/html; charset=utf-8"},
      {".htm", "text/html; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".json", "application/json"},
      {".map", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},
      {".gif", "image/gif"},
      {".ico", "image/vnd.microsoft.icon"},
      {".webp", "image/webp"},
      {".woff", "font/woff"},
      {".woff2", "font/woff2"},
      {".ttf", "font/ttf"},
      {".txt", "text/plain; charset=utf-8"},
      {".wasm", "application/wasm"},
      {".stl", "model/stl"},
      {".yaml", "application/yaml"},
      {".csv", "text/csv; charset=utf-8"},
  };
  std::string ext = file.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto it = kTypes.find(ext);
  return it == kTypes.end() ? std::string_view("application/octet-stream") : it->second;
}

Response StaticFiles::serve(const Request& req, const std::string& path) const {
  if (req.method() != http::verb::get && req.method() != http::verb::head)
    throw ApiError(http::status::method_not_allowed, "method_not_allowed",
                   "static files take GET or HEAD", {{"allow", "GET, HEAD"}});
  if (!enabled()) throw ApiError(http::status::not_found, "not_found", "no UI is configured");
  if (path.find('\\') != std::string::npos)
    throw ApiError(http::status::bad_request, "bad_path", "backslash in path", {{"path", path}});
  fs::path relative;
  for (const auto& segment : split_path(path)) {
    if (segment == ".." || segment == ".")
      throw ApiError(http::status::bad_request, "bad_path",
                     "path segments '.' and '..' are not allowed", {{"path", path}});
    relative /= segment;
  }
  fs::path file = root_ / relative;
  std::error_code ec;
  if (fs::is_directory(file, ec)) file /= "index.html";
  const fs::path resolved = fs::canonical(file, ec);
  // A symlink may point anywhere; only serve what really lies under the root.
  const auto [root_end, unused] =
      std::mismatch(root_.begin(), root_.end(), resolved.begin(), resolved.end());
  if (ec || root_end != root_.end() || !fs::is_regular_file(resolved, ec))
    throw ApiError(http::status::not_found, "not_found", "no file " + path, {{"path", path}});

  std::ifstream in(resolved, std::ios::binary);
  if (!in) throw ApiError(http::status::not_found, "not_found", "cannot read " + path);
  std::ostringstream body;
  body << in.rdbuf();
  Response res{http::status::ok, req.version()};
  res.set(http::field::content_type, mime_type(resolved));
  res.set(http::field::cache_control, "no-cache");
  res.set("X-Content-Type-Options", "nosniff");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body).str();
  res.prepare_payload();
  if (req.method() == http::verb::head) {
    const auto length = res.body().size();
    res.body().clear();
    res.content_length(length);
  }
  return res;
}

}  // namespace cranio::server
