// Skull models: upload a mesh or CT (the raw file is the body), list, inspect, download the
// surface mesh for the UI. The same bytes with the same import options give the same model.
#include <charconv>

#include "geometry/mesh_io.h"
#include "geometry/model_import.h"
#include "model_cache.h"
#include "services.h"
#include "util/clock.h"
#include "util/hash.h"

namespace cranio::server {
namespace {

json vec(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

json stats_json(const geometry::MeshStats& s) {
  return {{"vertices", s.vertices},
          {"triangles", s.triangles},
          {"bbox_min_mm", vec(s.bbox.min_mm)},
          {"bbox_max_mm", vec(s.bbox.max_mm)},
          {"extent_mm", vec(s.bbox.extent_mm())},
          {"open_edges", s.open_edges},
          {"non_manifold_edges", s.non_manifold_edges},
          {"components", s.components},
          {"degenerate_triangles", s.degenerate_triangles},
          {"surface_area_mm2", s.surface_area_mm2}};
}

// The file name: ?name=, else Content-Disposition's filename.
std::string file_name(const RequestContext& ctx) {
  if (auto n = ctx.query_param("name")) return *n;
  const std::string cd(ctx.request()["Content-Disposition"]);
  const auto at = cd.find("filename=");
  if (at == std::string::npos) return "";
  std::string name = cd.substr(at + 9);
  if (!name.empty() && name.front() == '"') name = name.substr(1, name.find('"', 1) - 1);
  return name;
}

json model_row_json(const storage::Statement& st) {
  json info = json::parse(st.column_text(6), nullptr, false);
  json import = json::parse(st.column_text(4), nullptr, false);
  const int64_t id = st.column_int64(0);
  return {{"id", id},
          {"name", st.column_text(1)},
          {"kind", st.column_text(2)},
          {"format", st.column_text(3)},
          {"import", import},
          {"source_hash", st.column_text(5)},
          {"stats", info.value("stats", json::object())},
          {"volume", info.value("volume", json())},
          {"created_at", st.column_text(7)},
          {"mesh_href", "/api/v1/models/" + std::to_string(id) + "/mesh"}};
}

constexpr const char* kModelColumns =
    "id, name, kind, format, import_options, source_hash, info, created_at, mesh_hash";

json select_model(Services& s, const std::string& where, int64_t id) {
  return s.db.with([&](storage::Database& db) {
    auto st = db.prepare(std::string("SELECT ") + kModelColumns + " FROM models WHERE " + where);
    st.bind(1, id);
    st.step();
    return model_row_json(st);
  });
}

}  // namespace

json create_model(Services& s, std::optional<int64_t> token_id, const std::string& actor,
                  const ModelUpload& upload, bool* created) {
  geometry::ImportOptions options;
  options.unit = upload.unit;
  options.iso_hu = upload.iso_hu;
  const std::string source_hash = sha256_hex(upload.bytes);
  // Same bytes, same options: the model that exists (checked before the costly import).
  auto existing = s.db.with([&](storage::Database& db) -> std::optional<json> {
    auto st = db.prepare(std::string("SELECT ") + kModelColumns +
                         " FROM models WHERE source_hash = ? AND json_extract(import_options, "
                         "'$.unit') IS ? AND (kind = 'mesh' OR json_extract(import_options, "
                         "'$.iso_hu') = ?)");
    st.bind(1, source_hash);
    if (options.unit)
      st.bind(2, *options.unit);
    else
      st.bind_null(2);
    st.bind(3, options.iso_hu);
    if (!st.step()) return std::nullopt;
    return model_row_json(st);
  });
  *created = !existing;
  if (existing) return *existing;

  geometry::ImportedModel model;
  try {
    model = geometry::import_model(upload.bytes, upload.file_name, upload.media_type, options);
  } catch (const geometry::ImportError& e) {
    json details = e.details();
    details["supported"] = geometry::supported_formats();
    throw ApiError(http::status::unprocessable_entity, e.code(), e.what(), details);
  }
  json options_json = {{"unit", options.unit ? json(*options.unit) : json()},
                       {"scale_to_mm", model.scale_to_mm}};
  if (model.kind == "ct") options_json["iso_hu"] = options.iso_hu;
  const auto stats = geometry::compute_stats(model.mesh);
  json info = {{"stats", stats_json(stats)}};
  if (model.kind == "ct") info["volume"] = model.volume;
  s.put_blob(token_id, upload.bytes,
             upload.media_type.empty() ? "application/octet-stream" : upload.media_type);
  const std::string mesh_hash =
      s.put_blob(token_id, geometry::write_binary_stl(model.mesh), "model/stl");
  const std::string display = upload.file_name.empty() ? "model" : upload.file_name;
  const int64_t id = s.db.with([&](storage::Database& db) {
    auto st = db.prepare(
        "INSERT INTO models(name, kind, format, source_hash, import_options, mesh_hash, info, "
        "created_at, created_by) VALUES(?,?,?,?,?,?,?,?,?)");
    st.bind(1, display).bind(2, model.kind).bind(3, model.format).bind(4, source_hash);
    st.bind(5, options_json.dump())
        .bind(6, mesh_hash)
        .bind(7, info.dump())
        .bind(8, utc_now_iso8601());
    if (token_id)
      st.bind(9, *token_id);
    else
      st.bind_null(9);
    st.run();
    return db.last_insert_rowid();
  });
  s.audit.append(
      token_id, actor, "model.create", "model/" + std::to_string(id), "ok",
      json{{"name", display}, {"kind", model.kind}, {"triangles", stats.triangles}}.dump());
  return select_model(s, "id = ?", id);
}

void register_model_routes(Router& router, Services& s) {
  router.add(http::verb::post, "/api/v1/models", auth::Role::kPlanner, [&s](RequestContext& ctx) {
    ModelUpload upload{ctx.request().body(), file_name(ctx),
                       std::string(ctx.request()[http::field::content_type]), std::nullopt, 300.0};
    if (auto unit = ctx.query_param("unit")) upload.unit = *unit;
    if (auto iso = ctx.query_param("iso_hu")) {
      double v = 0;
      auto [ptr, ec] = std::from_chars(iso->data(), iso->data() + iso->size(), v);
      if (ec != std::errc() || ptr != iso->data() + iso->size() || !std::isfinite(v))
        throw ApiError(http::status::bad_request, "bad_parameter",
                       "query 'iso_hu' must be a number",
                       {{"parameter", "iso_hu"}, {"value", *iso}});
      upload.iso_hu = v;
    }
    bool created = false;
    json model = create_model(s, ctx.token_id(), ctx.actor(), upload, &created);
    return ctx.reply(created ? http::status::created : http::status::ok, model);
  });

  router.add(http::verb::get, "/api/v1/models", auth::Role::kViewer, [&s](RequestContext& ctx) {
    json items = json::array();
    s.db.with([&](storage::Database& db) {
      auto st =
          db.prepare(std::string("SELECT ") + kModelColumns + " FROM models ORDER BY id DESC");
      while (st.step()) items.push_back(model_row_json(st));
    });
    return ctx.reply(http::status::ok, {{"items", items}});
  });

  auto find = [&s](RequestContext& ctx, std::string* mesh_hash) {
    const int64_t id = ctx.param_id("id");
    auto found = s.db.with([&](storage::Database& db) -> std::optional<json> {
      auto st = db.prepare(std::string("SELECT ") + kModelColumns + " FROM models WHERE id = ?");
      st.bind(1, id);
      if (!st.step()) return std::nullopt;
      if (mesh_hash) *mesh_hash = st.column_text(8);
      return model_row_json(st);
    });
    if (!found)
      throw ApiError(http::status::not_found, "not_found", "no model " + std::to_string(id),
                     {{"id", id}});
    return *found;
  };

  router.add(
      http::verb::get, "/api/v1/models/{id}", auth::Role::kViewer,
      [find](RequestContext& ctx) { return ctx.reply(http::status::ok, find(ctx, nullptr)); });

  router.add(http::verb::get, "/api/v1/models/{id}/mesh", auth::Role::kViewer,
             [&s, find](RequestContext& ctx) {
               std::string mesh_hash;
               find(ctx, &mesh_hash);
               return bytes_response(ctx.request(), "model/stl", mesh_hash,
                                     s.blobs.read(mesh_hash));
             });
}

}  // namespace cranio::server
