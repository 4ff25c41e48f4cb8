// Blobs: raw files (meshes, CT volumes, point clouds, recordings) stored by content hash.
// Later resources (models, recordings) refer to blobs by hash.
#include <fstream>
#include <sstream>

#include "services.h"
#include "util/clock.h"

namespace cranio::server {
namespace {

json blob_json(const std::string& hash, int64_t size, const std::string& media_type,
               const std::string& created_at) {
  return {{"hash", hash},
          {"size_bytes", size},
          {"media_type", media_type},
          {"created_at", created_at},
          {"href", "/api/v1/blobs/" + hash}};
}

}  // namespace

std::string Services::put_blob(std::optional<int64_t> token_id, std::string_view bytes,
                               const std::string& media_type, bool* created) const {
  // The file is durable before the row exists: a crash in between leaves an orphan file,
  // never a row pointing at nothing.
  const auto ref = blobs.put(bytes);
  const bool inserted = db.with([&](storage::Database& d) {
    auto st = d.prepare(
        "INSERT INTO blobs(hash, size_bytes, media_type, created_at, created_by) "
        "VALUES(?,?,?,?,?) ON CONFLICT DO NOTHING");
    st.bind(1, ref.hash).bind(2, static_cast<int64_t>(ref.size_bytes)).bind(3, media_type);
    st.bind(4, utc_now_iso8601());
    if (token_id)
      st.bind(5, *token_id);
    else
      st.bind_null(5);
    st.run();
    return d.changes() > 0;
  });
  if (created) *created = inserted;
  return ref.hash;
}

void register_blob_routes(Router& router, Services& s) {
  router.add_upload(
      http::verb::post, "/api/v1/blobs", auth::Role::kPlanner, [&s](RequestContext& ctx) {
        const auto& body = ctx.request().body();
        if (body.empty())
          throw ApiError(http::status::unprocessable_entity, "empty_body",
                         "send the file's bytes as the request body");
        std::string media(ctx.request()[http::field::content_type]);
        if (media.empty()) media = "application/octet-stream";
        if (media.size() > 200)
          throw ApiError(http::status::bad_request, "bad_header", "Content-Type is too long");
        bool inserted = false;
        const std::string hash = s.put_blob(ctx.token_id(), body, media, &inserted);
        const std::string now = utc_now_iso8601();
        if (inserted)
          s.record(ctx, "blob.create", "blob/" + hash,
                   {{"size_bytes", body.size()}, {"media_type", media}});
        return ctx.reply(inserted ? http::status::created : http::status::ok,
                         blob_json(hash, static_cast<int64_t>(body.size()), media, now));
      });

  router.add(http::verb::get, "/api/v1/blobs", auth::Role::kViewer, [&s](RequestContext& ctx) {
    json items = json::array();
    s.db.with([&](storage::Database& db) {
      auto st = db.prepare(
          "SELECT hash, size_bytes, media_type, created_at FROM blobs ORDER BY created_at DESC");
      while (st.step())
        items.push_back(
            blob_json(st.column_text(0), st.column_int64(1), st.column_text(2), st.column_text(3)));
    });
    return ctx.reply(http::status::ok, {{"items", items}});
  });

  // A planner's: an uploaded DICOM series holds its patient's identity in every header (PHI).
  router.add(http::verb::get, "/api/v1/blobs/{hash}", auth::Role::kPlanner,
             [&s](RequestContext& ctx) {
               const std::string& hash = ctx.param("hash");
               if (!storage::BlobStore::is_valid_hash(hash))
                 throw ApiError(http::status::bad_request, "bad_parameter",
                                "a blob hash is 64 lower-case hex digits", {{"hash", hash}});
               std::string media = s.db.with([&](storage::Database& db) {
                 auto st = db.prepare("SELECT media_type FROM blobs WHERE hash = ?");
                 st.bind(1, hash);
                 return st.step() ? st.column_text(0) : std::string();
               });
               if (media.empty() || !s.blobs.contains(hash))
                 throw ApiError(http::status::not_found, "not_found", "no blob " + hash);
               return bytes_response(ctx.request(), media, hash, s.blobs.read(hash));
             });
}

}  // namespace cranio::server
