// The planning catalogue in SQLite: models, plans and registrations. Every SQL statement about
// them lives here (routes and the session builder call these), like SessionStore for sessions.
// Rows come back as plain structs; the routes turn them into the API's JSON.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "storage/database.h"

namespace cranio::server {

using nlohmann::json;

struct ModelRow {
  int64_t id = 0;
  std::string name, kind, format, source_hash, mesh_hash, created_at;
  json import_options = json::object(), info = json::object();
};

// A DICOM or NIfTI model imported before CT volumes were read in the patient frame
// (2026-12-18): its mesh and plans are in another frame than its voxels would now be.
bool ct_frame_outdated(const ModelRow& m);

struct PlanRow {
  int64_t id = 0, model_id = 0;
  std::string planner, result_hash, created_at;
  json request = json::object(), summary = json::object();
};

struct RegistrationRow {
  int64_t id = 0, model_id = 0;
  std::string cloud_hash, created_at;
  json request = json::object(), result = json::object();
};

class CatalogStore {
 public:
  explicit CatalogStore(storage::Database& db) : db_(db) {}

  // Models.
  std::optional<ModelRow> model(int64_t id) const;
  // The model made from these bytes with these import options, if any.
  std::optional<ModelRow> model_from_source(const std::string& source_hash,
                                            const std::optional<std::string>& unit, double iso_hu,
                                            const std::string& series_uid = "") const;
  std::vector<ModelRow> models() const;  // newest first
  int64_t model_count() const;
  int64_t add_model(const ModelRow& row, std::optional<int64_t> created_by);

  // Plans.
  std::optional<PlanRow> plan(int64_t id) const;
  std::vector<PlanRow> plans(int limit) const;  // newest first
  int64_t add_plan(const PlanRow& row, std::optional<int64_t> created_by);

  // Registrations.
  std::optional<RegistrationRow> registration(int64_t id) const;
  std::vector<RegistrationRow> registrations(int limit) const;  // newest first
  int64_t add_registration(const RegistrationRow& row, std::optional<int64_t> created_by);

 private:
  storage::Database& db_;
};

}  // namespace cranio::server
