// JSON forms of PlanRequest and PlanResult (the REST API, the CLI and the planner plugin all
// use these). Angles are degrees in JSON ("tilt_deg"), radians inside.
#pragma once

#include <nlohmann/json.hpp>

#include "planning/plan_types.h"

namespace cranio::planning {

// Throws PlanError("invalid_parameter", …, {"field": name}) for a missing, mistyped or
// unknown field. Absent optional fields keep PlanRequest's defaults.
PlanRequest request_from_json(const nlohmann::json& j);
nlohmann::json request_to_json(const PlanRequest& r);

// Waypoints are columnar: {"columns": [...], "rows": [[...], ...]}.
nlohmann::json result_to_json(const PlanResult& r, const PlanRequest& request);
// Columns of a trajectory table, shared by JSON and CSV.
const std::vector<std::string>& waypoint_columns();
std::vector<double> waypoint_row(const Waypoint& w);
// The inverse of a trajectory table in result_to_json (a stored plan back into waypoints).
// Throws PlanError("invalid_plan", …) for a table of another shape.
std::vector<Waypoint> waypoints_from_json(const nlohmann::json& table);

}  // namespace cranio::planning
