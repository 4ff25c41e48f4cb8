// Skull models: upload a mesh or CT (the raw file is the body), list, inspect, download the
// surface mesh for the UI. The same bytes with the same import options give the same model.
#include <charconv>

#include "geometry/mesh_io.h"
#include "geometry/model_import.h"
#include "geometry/volume_slice.h"
#include "model_cache.h"
#include "model_import_child.h"
#include "services.h"
#include "store/catalog_store.h"
#include "util/clock.h"
#include "util/coded_error.h"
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

// ?key= as an integer in [lo, hi], else `fallback`; 422 naming the parameter otherwise.
int int_param(const RequestContext& ctx, const std::string& key, int fallback, int lo, int hi) {
  const auto text = ctx.query_param(key);
  if (!text) return fallback;
  int v = 0;
  const auto [end, ec] = std::from_chars(text->data(), text->data() + text->size(), v);
  if (ec != std::errc() || end != text->data() + text->size() || v < lo || v > hi)
    throw ApiError(
        http::status::unprocessable_entity, "validation_failed",
        key + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]",
        {{"parameter", key}, {"value", text->substr(0, 40)}});
  return v;
}

// One CT slice for the surgeon's views: 8-bit pixels (base64) and where they are in the model
// frame (see geometry/volume_slice.h).
json slice_json(Services& s, const RequestContext& ctx, const ModelRow& m) {
  if (m.kind != "ct")
    throw ApiError(http::status::conflict, "not_a_ct",
                   "model " + std::to_string(m.id) + " is a mesh (" + m.format +
                       "): slices exist only for CT models",
                   {{"id", m.id}, {"kind", m.kind}});
  if (ct_frame_outdated(m))
    throw ApiError(http::status::conflict, "model_frame_outdated",
                   "model " + std::to_string(m.id) +
                       " was imported before CT volumes were read in the patient frame: upload "
                       "its file again");
  const std::string axis_name = ctx.query_param("axis").value_or("axial");
  const auto axis = geometry::parse_slice_axis(axis_name);
  if (!axis)
    throw ApiError(http::status::unprocessable_entity, "validation_failed",
                   "axis must be axial, coronal or sagittal",
                   {{"parameter", "axis"}, {"value", axis_name.substr(0, 40)}});
  std::shared_ptr<const geometry::ScalarVolume> volume;
  try {
    volume = s.models.volume(m.source_hash, m.name, m.import_options.value("series_uid", ""));
  } catch (const CodedError& e) {
    throw ApiError(http::status::conflict, "model_unreadable",
                   "model " + std::to_string(m.id) + ": its CT cannot be read again: " + e.what());
  }
  const int count = geometry::slice_count(*volume, *axis);
  const int index = int_param(ctx, "index", count / 2, 0, count - 1);
  const int max_px = int_param(ctx, "max_px", 256, 16, 1024);
  const int lo_hu = int_param(ctx, "lo_hu", -200, -4000, 30000);
  const int hi_hu = int_param(ctx, "hi_hu", 1600, -4000, 30000);
  if (lo_hu >= hi_hu)
    throw ApiError(http::status::unprocessable_entity, "validation_failed",
                   "lo_hu must be below hi_hu", {{"parameter", "lo_hu"}});
  const geometry::VolumeSlice sl =
      geometry::slice_volume(*volume, *axis, index, max_px, lo_hu, hi_hu);
  return {{"model_id", m.id},
          {"axis", axis_name},
          {"index", index},
          {"count", count},
          {"width", sl.width},
          {"height", sl.height},
          {"stride", sl.stride},
          {"window_hu", {lo_hu, hi_hu}},
          {"corner_mm", vec(sl.corner_mm)},
          {"u_mm", vec(sl.u_mm)},
          {"v_mm", vec(sl.v_mm)},
          {"pixels", base64({reinterpret_cast<const char*>(sl.pixels.data()), sl.pixels.size()})}};
}

// A DICOM series' patient and study identifiers are PHI: planners and above see them (they
// must confirm whose skull they plan on); a viewer — a theatre wall display — does not.
bool may_see_phi(const RequestContext& ctx) {
  return ctx.token() && auth::role_at_least(ctx.token()->role, auth::Role::kPlanner);
}

json model_json(const ModelRow& m, bool phi) {
  json out = {
      {"id", m.id},
      {"name", m.name},
      {"kind", m.kind},
      {"format", m.format},
      {"import", m.import_options},
      {"source_hash", m.source_hash},
      {"stats", m.info.value("stats", json::object())},
      {"volume", m.info.value("volume", json())},
      {"created_at", m.created_at},
      {"mesh_href", "/api/v1/models/" + std::to_string(m.id) + "/mesh"},
      {"thickness_href", "/api/v1/models/" + std::to_string(m.id) + "/thickness"},
      {"slice_href",
       m.kind == "ct" ? json("/api/v1/models/" + std::to_string(m.id) + "/slice") : json(nullptr)}};
  if (m.info.contains("patient")) {
    out["patient"] = phi ? m.info["patient"] : json{{"hidden", "needs the planner role"}};
    if (!phi) {  // the series' UID identifies the scan too
      if (out["volume"].is_object()) out["volume"].erase("series_uid");
      if (out["import"].is_object()) out["import"].erase("series_uid");
    }
  }
  return out;
}

}  // namespace

json create_model(Services& s, std::optional<int64_t> token_id, const std::string& actor,
                  const ModelUpload& upload, bool* created) {
  geometry::ImportOptions options;
  options.unit = upload.unit;
  options.iso_hu = upload.iso_hu;
  options.series_uid = upload.series_uid;
  const std::string source_hash = sha256_hex(upload.bytes);
  // Same bytes, same options: the model that exists (checked before the costly import).
  auto existing =
      s.catalog.model_from_source(source_hash, options.unit, options.iso_hu, options.series_uid);
  *created = !existing;
  if (existing) return model_json(*existing, true);  // the uploader is a planner or above

  geometry::ImportedModel model;
  try {
    model = import_model_in_child(upload.bytes, upload.file_name, upload.media_type, options,
                                  import_limits(s.config.import_timeout_s));
  } catch (const geometry::ImportError& e) {
    json details = e.details();
    details["supported"] = geometry::supported_formats();
    throw ApiError(http::status::unprocessable_entity, e.code(), e.what(), details);
  }
  json options_json = {{"unit", options.unit ? json(*options.unit) : json()},
                       {"scale_to_mm", model.scale_to_mm}};
  if (model.kind == "ct") {
    options_json["iso_hu"] = options.iso_hu;
    // Since 2026-12-18 a CT's mesh and voxels are in the patient frame; older CT models are
    // not reused for the same bytes (their DICOM or NIfTI frame was another).
    options_json["frame"] = "patient";
  }
  if (!options.series_uid.empty()) options_json["series_uid"] = options.series_uid;
  const auto stats = geometry::compute_stats(model.mesh);
  json info = {{"stats", stats_json(stats)}};
  if (model.kind == "ct") info["volume"] = model.volume;
  if (!model.patient.is_null()) info["patient"] = model.patient;
  info.update(upload.extra_info);
  s.put_blob(token_id, upload.bytes,
             upload.media_type.empty() ? "application/octet-stream" : upload.media_type);
  const std::string mesh_hash =
      s.put_blob(token_id, geometry::write_binary_stl(model.mesh), "model/stl");
  const std::string display = upload.file_name.empty() ? "model" : upload.file_name;
  ModelRow row;
  row.name = display;
  row.kind = model.kind;
  row.format = model.format;
  row.source_hash = source_hash;
  row.import_options = options_json;
  row.mesh_hash = mesh_hash;
  row.info = info;
  const int64_t id = s.catalog.add_model(row, token_id);
  s.audit.append(
      token_id, actor, "model.create", "model/" + std::to_string(id), "ok",
      json{{"name", display}, {"kind", model.kind}, {"triangles", stats.triangles}}.dump());
  return model_json(*s.catalog.model(id), true);
}

void register_model_routes(Router& router, Services& s) {
  router.add_upload(
      http::verb::post, "/api/v1/models", auth::Role::kPlanner, [&s](RequestContext& ctx) {
        ModelUpload upload{ctx.request().body(),
                           file_name(ctx),
                           std::string(ctx.request()[http::field::content_type]),
                           std::nullopt,
                           300.0,
                           ""};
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
        if (auto uid = ctx.query_param("series_uid")) {
          // A DICOM UID: digits and dots, at most 64 characters (PS3.5 §9).
          if (uid->empty() || uid->size() > 64 ||
              uid->find_first_not_of("0123456789.") != std::string::npos)
            throw ApiError(http::status::bad_request, "bad_parameter",
                           "query 'series_uid' must be a DICOM UID (digits and dots, ≤ 64)",
                           {{"parameter", "series_uid"}, {"value", uid->substr(0, 80)}});
          upload.series_uid = *uid;
        }
        bool created = false;
        json model = create_model(s, ctx.token_id(), ctx.actor(), upload, &created);
        return ctx.reply(created ? http::status::created : http::status::ok, model);
      });

  router.add(http::verb::get, "/api/v1/models", auth::Role::kViewer, [&s](RequestContext& ctx) {
    json items = json::array();
    for (const auto& m : s.catalog.models()) items.push_back(model_json(m, may_see_phi(ctx)));
    return ctx.reply(http::status::ok, {{"items", items}});
  });

  auto find = [&s](RequestContext& ctx) {
    const int64_t id = ctx.param_id("id");
    auto found = s.catalog.model(id);
    if (!found)
      throw ApiError(http::status::not_found, "not_found", "no model " + std::to_string(id),
                     {{"id", id}});
    return *found;
  };

  router.add(http::verb::get, "/api/v1/models/{id}", auth::Role::kViewer,
             [find](RequestContext& ctx) {
               return ctx.reply(http::status::ok, model_json(find(ctx), may_see_phi(ctx)));
             });

  router.add(http::verb::get, "/api/v1/models/{id}/slice", auth::Role::kViewer,
             [&s, find](RequestContext& ctx) {
               return ctx.reply(http::status::ok, slice_json(s, ctx, find(ctx)));
             });

  router.add(http::verb::get, "/api/v1/models/{id}/thickness", auth::Role::kViewer,
             [&s, find](RequestContext& ctx) {
               const ModelRow m = find(ctx);
               const auto t = s.models.thickness(m.mesh_hash);
               std::string body(reinterpret_cast<const char*>(t->data()),
                                t->size() * sizeof(float));
               return bytes_response(ctx.request(), "application/octet-stream",
                                     m.mesh_hash + "-thickness-1", std::move(body));
             });

  router.add(http::verb::get, "/api/v1/models/{id}/mesh", auth::Role::kViewer,
             [&s, find](RequestContext& ctx) {
               const ModelRow m = find(ctx);
               return bytes_response(ctx.request(), "model/stl", m.mesh_hash,
                                     s.blobs.read(m.mesh_hash));
             });
}

}  // namespace cranio::server
