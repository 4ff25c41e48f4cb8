#include "store/catalog_store.h"

#include "util/clock.h"

namespace cranio::server {

bool ct_frame_outdated(const ModelRow& m) {
  return !m.import_options.contains("frame") &&
         (m.format == "dicom-zip" || m.format == "nii" || m.format == "nii.gz");
}

namespace {

constexpr const char* kModelColumns =
    "id, name, kind, format, import_options, source_hash, info, created_at, mesh_hash";
constexpr const char* kPlanColumns =
    "id, model_id, planner, request, summary, result_hash, created_at";
constexpr const char* kRegistrationColumns =
    "id, model_id, cloud_hash, request, result, created_at";

json parsed(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? json::object() : j;
}

ModelRow model_row(const storage::Statement& st) {
  ModelRow m;
  m.id = st.column_int64(0);
  m.name = st.column_text(1);
  m.kind = st.column_text(2);
  m.format = st.column_text(3);
  m.import_options = parsed(st.column_text(4));
  m.source_hash = st.column_text(5);
  m.info = parsed(st.column_text(6));
  m.created_at = st.column_text(7);
  m.mesh_hash = st.column_text(8);
  return m;
}

PlanRow plan_row(const storage::Statement& st) {
  PlanRow p;
  p.id = st.column_int64(0);
  p.model_id = st.column_int64(1);
  p.planner = st.column_text(2);
  p.request = parsed(st.column_text(3));
  p.summary = parsed(st.column_text(4));
  p.result_hash = st.column_text(5);
  p.created_at = st.column_text(6);
  return p;
}

RegistrationRow registration_row(const storage::Statement& st) {
  RegistrationRow r;
  r.id = st.column_int64(0);
  r.model_id = st.column_int64(1);
  r.cloud_hash = st.column_text(2);
  r.request = parsed(st.column_text(3));
  r.result = parsed(st.column_text(4));
  r.created_at = st.column_text(5);
  return r;
}

void bind_creator(storage::Statement& st, int index, std::optional<int64_t> created_by) {
  if (created_by)
    st.bind(index, *created_by);
  else
    st.bind_null(index);
}

template <typename Row, typename Read>
std::optional<Row> one(storage::Database& database, const std::string& sql, int64_t id, Read read) {
  return database.with([&](storage::Database& db) -> std::optional<Row> {
    auto st = db.prepare(sql);
    st.bind(1, id);
    if (!st.step()) return std::nullopt;
    return read(st);
  });
}

template <typename Row, typename Read>
std::vector<Row> many(storage::Database& database, const std::string& sql, Read read) {
  return database.with([&](storage::Database& db) {
    std::vector<Row> out;
    auto st = db.prepare(sql);
    while (st.step()) out.push_back(read(st));
    return out;
  });
}

}  // namespace

std::optional<ModelRow> CatalogStore::model(int64_t id) const {
  return one<ModelRow>(db_, std::string("SELECT ") + kModelColumns + " FROM models WHERE id = ?",
                       id, model_row);
}

std::optional<ModelRow> CatalogStore::model_from_source(const std::string& source_hash,
                                                        const std::optional<std::string>& unit,
                                                        double iso_hu,
                                                        const std::string& series_uid) const {
  return db_.with([&](storage::Database& db) -> std::optional<ModelRow> {
    // The same question in each store's JSON dialect (SQLite's IS is PostgreSQL's IS NOT
    // DISTINCT FROM: NULL equals NULL).
    const char* where =
        db.dialect() == storage::Dialect::kSqlite
            ? " FROM models WHERE source_hash = ? AND json_extract(import_options, '$.unit') IS ? "
              "AND (kind = 'mesh' OR json_extract(import_options, '$.iso_hu') = ?) AND "
              "json_extract(import_options, '$.series_uid') IS ? AND (kind = 'mesh' OR "
              "json_extract(import_options, '$.frame') = 'patient')"
            : " FROM models WHERE source_hash = ? AND (import_options::jsonb->>'unit') IS NOT "
              "DISTINCT FROM ?::text AND (kind = 'mesh' OR (import_options::jsonb->>'iso_hu')"
              "::float8 = ?::float8) AND (import_options::jsonb->>'series_uid') IS NOT DISTINCT "
              "FROM ?::text AND (kind = 'mesh' OR (import_options::jsonb->>'frame') = 'patient')";
    auto st = db.prepare(std::string("SELECT ") + kModelColumns + where);
    st.bind(1, source_hash);
    if (unit)
      st.bind(2, *unit);
    else
      st.bind_null(2);
    st.bind(3, iso_hu);
    if (series_uid.empty())
      st.bind_null(4);
    else
      st.bind(4, series_uid);
    if (!st.step()) return std::nullopt;
    return model_row(st);
  });
}

std::vector<ModelRow> CatalogStore::models() const {
  return many<ModelRow>(
      db_, std::string("SELECT ") + kModelColumns + " FROM models ORDER BY id DESC", model_row);
}

int64_t CatalogStore::model_count() const {
  return db_.with([](storage::Database& db) {
    auto st = db.prepare("SELECT COUNT(*) FROM models");
    return st.step() ? st.column_int64(0) : int64_t{0};
  });
}

int64_t CatalogStore::add_model(const ModelRow& m, std::optional<int64_t> created_by) {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare(
        "INSERT INTO models(name, kind, format, source_hash, import_options, mesh_hash, info, "
        "created_at, created_by) VALUES(?,?,?,?,?,?,?,?,?)");
    st.bind(1, m.name).bind(2, m.kind).bind(3, m.format).bind(4, m.source_hash);
    st.bind(5, m.import_options.dump()).bind(6, m.mesh_hash).bind(7, m.info.dump());
    st.bind(8, m.created_at.empty() ? utc_now_iso8601() : m.created_at);
    bind_creator(st, 9, created_by);
    st.run();
    return db.last_insert_rowid();
  });
}

std::optional<PlanRow> CatalogStore::plan(int64_t id) const {
  return one<PlanRow>(db_, std::string("SELECT ") + kPlanColumns + " FROM plans WHERE id = ?", id,
                      plan_row);
}

std::vector<PlanRow> CatalogStore::plans(int limit) const {
  return many<PlanRow>(db_,
                       std::string("SELECT ") + kPlanColumns +
                           " FROM plans ORDER BY id DESC LIMIT " + std::to_string(limit),
                       plan_row);
}

int64_t CatalogStore::add_plan(const PlanRow& p, std::optional<int64_t> created_by) {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare(
        "INSERT INTO plans(model_id, planner, request, summary, result_hash, created_at, "
        "created_by) VALUES(?,?,?,?,?,?,?)");
    st.bind(1, p.model_id).bind(2, p.planner).bind(3, p.request.dump()).bind(4, p.summary.dump());
    st.bind(5, p.result_hash).bind(6, p.created_at.empty() ? utc_now_iso8601() : p.created_at);
    bind_creator(st, 7, created_by);
    st.run();
    return db.last_insert_rowid();
  });
}

std::optional<RegistrationRow> CatalogStore::registration(int64_t id) const {
  return one<RegistrationRow>(
      db_, std::string("SELECT ") + kRegistrationColumns + " FROM registrations WHERE id = ?", id,
      registration_row);
}

std::vector<RegistrationRow> CatalogStore::registrations(int limit) const {
  return many<RegistrationRow>(db_,
                               std::string("SELECT ") + kRegistrationColumns +
                                   " FROM registrations ORDER BY id DESC LIMIT " +
                                   std::to_string(limit),
                               registration_row);
}

int64_t CatalogStore::add_registration(const RegistrationRow& r,
                                       std::optional<int64_t> created_by) {
  return db_.with([&](storage::Database& db) {
    auto st = db.prepare(
        "INSERT INTO registrations (model_id, cloud_hash, request, result, created_at, "
        "created_by) VALUES (?, ?, ?, ?, ?, ?)");
    st.bind(1, r.model_id).bind(2, r.cloud_hash).bind(3, r.request.dump()).bind(4, r.result.dump());
    st.bind(5, r.created_at.empty() ? utc_now_iso8601() : r.created_at);
    bind_creator(st, 6, created_by);
    st.run();
    return db.last_insert_rowid();
  });
}

}  // namespace cranio::server
