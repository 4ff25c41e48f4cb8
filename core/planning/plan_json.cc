#include "planning/plan_json.h"

#include <cmath>
#include <set>

namespace cranio::planning {
namespace {

using nlohmann::json;
constexpr double kDeg = M_PI / 180.0;

[[noreturn]] void bad(const std::string& field, const std::string& what) {
  throw PlanError("invalid_parameter", field + ": " + what, {{"field", field}});
}

Eigen::Vector3d vec3(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 3) bad(field, "must be an array of three numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) bad(field, "must be an array of three numbers");
    v[i] = j[i].get<double>();
  }
  if (!v.allFinite()) bad(field, "must be finite");
  return v;
}

double number(const json& j, const std::string& field) {
  if (!j.is_number()) bad(field, "must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) bad(field, "must be finite");
  return v;
}

json vec_json(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

json contour_json(const std::vector<ContourSample>& c) {
  json rows = json::array();
  for (const auto& s : c)
    rows.push_back({s.phi_rad, s.rho_mm, s.z_mm, s.point_mm.x(), s.point_mm.y(), s.point_mm.z(),
                    s.interpolated ? 1 : 0});
  return {{"columns", {"phi_rad", "rho_mm", "z_mm", "x_mm", "y_mm", "z_model_mm", "interpolated"}},
          {"rows", rows}};
}

json gaps_json(const std::vector<GapReport>& gaps) {
  json out = json::array();
  for (const auto& g : gaps)
    out.push_back({{"kind", g.kind},
                   {"from_deg", g.from_deg},
                   {"to_deg", g.to_deg},
                   {"lines", g.lines},
                   {"width_mm", {g.width_min_mm, g.width_max_mm}},
                   {"depth_mm", {g.depth_min_mm, g.depth_max_mm}}});
  return out;
}

json warnings_json(const std::vector<PlanWarning>& warnings) {
  json out = json::array();
  for (const auto& w : warnings)
    out.push_back({{"code", w.code}, {"message", w.message}, {"details", w.details}});
  return out;
}

json path_json(const std::vector<Waypoint>& path) {
  json rows = json::array();
  for (const auto& w : path) rows.push_back(waypoint_row(w));
  return {{"columns", waypoint_columns()}, {"rows", rows}};
}

}  // namespace

const std::vector<std::string>& waypoint_columns() {
  static const std::vector<std::string> kColumns = {"x_mm",  "y_mm", "z_mm", "qw",
                                                    "qx",    "qy",   "qz",   "phi_rad",
                                                    "alpha", "turn", "xi",   "clearance_mm"};
  return kColumns;
}

std::vector<double> waypoint_row(const Waypoint& w) {
  return {w.position_mm.x(), w.position_mm.y(),           w.position_mm.z(), w.orientation.w(),
          w.orientation.x(), w.orientation.y(),           w.orientation.z(), w.phi_rad,
          w.alpha,           static_cast<double>(w.turn), w.progress,        w.clearance_mm};
}

PlanRequest request_from_json(const json& j) {
  if (!j.is_object()) bad("(body)", "the plan request must be a JSON object");
  PlanRequest r;
  static const std::set<std::string> kKnown = {"center_mm",
                                               "axis",
                                               "use_outer_normal",
                                               "radius_mm",
                                               "depth_mm",
                                               "depth_per_turn_mm",
                                               "tilt_deg",
                                               "x_init",
                                               "reference",
                                               "phi_start_deg",
                                               "samples_per_turn",
                                               "waypoint_spacing_mm",
                                               "smoothing_sigma_mm",
                                               "dura_margin_mm",
                                               "tool_radius_mm",
                                               "feed_mm_s",
                                               "min_thickness_mm",
                                               "max_thickness_mm",
                                               "merge_gap_mm",
                                               "max_hole_deg",
                                               "max_surface_slope_deg",
                                               "ball_clearance",
                                               "model_id",
                                               "planner"};
  for (const auto& [key, value] : j.items())
    if (!kKnown.count(key)) bad(key, "unknown field");
  if (!j.contains("center_mm")) bad("center_mm", "is required");
  r.center_mm = vec3(j["center_mm"], "center_mm");
  const bool outer_normal = j.contains("use_outer_normal") && j["use_outer_normal"] == true;
  if (j.contains("axis") && !j["axis"].is_null()) {
    if (outer_normal) bad("axis", "give either axis or use_outer_normal, not both");
    r.axis = vec3(j["axis"], "axis");
    if (r.axis->norm() < 1e-9)
      throw PlanError("degenerate_axis", "axis: must not be zero", {{"field", "axis"}});
  } else if (!outer_normal) {
    bad("axis", "is required unless use_outer_normal is true");
  }
  if (j.contains("radius_mm")) r.radius_mm = number(j["radius_mm"], "radius_mm");
  if (j.contains("depth_mm")) r.depth_mm = number(j["depth_mm"], "depth_mm");
  if (j.contains("depth_per_turn_mm"))
    r.depth_per_turn_mm = number(j["depth_per_turn_mm"], "depth_per_turn_mm");
  if (j.contains("tilt_deg")) r.tilt_rad = number(j["tilt_deg"], "tilt_deg") * kDeg;
  if (j.contains("x_init")) r.x_init = vec3(j["x_init"], "x_init");
  if (j.contains("reference")) r.reference = vec3(j["reference"], "reference");
  if (j.contains("phi_start_deg"))
    r.phi_start_rad = number(j["phi_start_deg"], "phi_start_deg") * kDeg;
  if (j.contains("samples_per_turn")) {
    if (!j["samples_per_turn"].is_number_integer()) bad("samples_per_turn", "must be an integer");
    r.samples_per_turn = j["samples_per_turn"].get<int>();
  }
  if (j.contains("waypoint_spacing_mm"))
    r.waypoint_spacing_mm = number(j["waypoint_spacing_mm"], "waypoint_spacing_mm");
  if (j.contains("smoothing_sigma_mm"))
    r.smoothing_sigma_mm = number(j["smoothing_sigma_mm"], "smoothing_sigma_mm");
  if (j.contains("dura_margin_mm"))
    r.dura_margin_mm = number(j["dura_margin_mm"], "dura_margin_mm");
  if (j.contains("tool_radius_mm"))
    r.tool_radius_mm = number(j["tool_radius_mm"], "tool_radius_mm");
  if (j.contains("feed_mm_s")) r.feed_mm_s = number(j["feed_mm_s"], "feed_mm_s");
  if (j.contains("min_thickness_mm"))
    r.min_thickness_mm = number(j["min_thickness_mm"], "min_thickness_mm");
  if (j.contains("max_thickness_mm"))
    r.max_thickness_mm = number(j["max_thickness_mm"], "max_thickness_mm");
  if (j.contains("merge_gap_mm")) r.merge_gap_mm = number(j["merge_gap_mm"], "merge_gap_mm");
  if (j.contains("max_hole_deg")) r.max_hole_deg = number(j["max_hole_deg"], "max_hole_deg");
  if (j.contains("max_surface_slope_deg"))
    r.max_surface_slope_deg = number(j["max_surface_slope_deg"], "max_surface_slope_deg");
  if (j.contains("ball_clearance")) {
    if (!j["ball_clearance"].is_boolean()) bad("ball_clearance", "must be true or false");
    r.ball_clearance = j["ball_clearance"].get<bool>();
  }
  return r;
}

json request_to_json(const PlanRequest& r) {
  json j = {{"center_mm", vec_json(r.center_mm)},
            {"radius_mm", r.radius_mm},
            {"depth_mm", r.depth_mm},
            {"depth_per_turn_mm", r.depth_per_turn_mm},
            {"tilt_deg", r.tilt_rad / kDeg},
            {"phi_start_deg", r.phi_start_rad / kDeg},
            {"samples_per_turn", r.samples_per_turn},
            {"waypoint_spacing_mm", r.waypoint_spacing_mm},
            {"smoothing_sigma_mm", r.smoothing_sigma_mm},
            {"dura_margin_mm", r.dura_margin_mm},
            {"tool_radius_mm", r.tool_radius_mm},
            {"feed_mm_s", r.feed_mm_s},
            {"min_thickness_mm", r.min_thickness_mm},
            {"max_thickness_mm", r.max_thickness_mm},
            {"merge_gap_mm", r.merge_gap_mm},
            {"max_hole_deg", r.max_hole_deg},
            {"max_surface_slope_deg", r.max_surface_slope_deg},
            {"ball_clearance", r.ball_clearance}};
  if (r.axis)
    j["axis"] = vec_json(*r.axis);
  else
    j["use_outer_normal"] = true;
  if (r.x_init) j["x_init"] = vec_json(*r.x_init);
  if (r.reference) j["reference"] = vec_json(*r.reference);
  return j;
}

json result_to_json(const PlanResult& r, const PlanRequest& request) {
  double tmin = 1e300, tmax = -1e300, tsum = 0;
  for (double t : r.thickness_mm) {
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    tsum += t;
  }
  const double tmean = r.thickness_mm.empty() ? 0 : tsum / r.thickness_mm.size();
  return {{"request", request_to_json(request)},
          {"frame",
           {{"origin_mm", vec_json(r.origin_mm)},
            {"u", vec_json(r.u)},
            {"v", vec_json(r.v)},
            {"n", vec_json(r.n)}}},
          {"n_turns", r.n_turns},
          {"delta_h_mm", r.delta_h_mm},
          {"theta_total_rad", r.theta_total_rad},
          {"main_length_mm", r.main_length_mm},
          {"aux_length_mm", r.aux_length_mm},
          {"expected_time_s", r.expected_time_s},
          {"ball_clearance",
           {{"aux_mean_mm", r.clearance_aux_mean_mm},
            {"aux_max_mm", r.clearance_aux_max_mm},
            {"main_max_mm", r.clearance_main_max_mm}}},
          {"thickness",
           {{"min_mm", tmin}, {"max_mm", tmax}, {"mean_mm", tmean}, {"values_mm", r.thickness_mm}}},
          {"contours", {{"outer", contour_json(r.outer)}, {"inner", contour_json(r.inner)}}},
          {"gaps", gaps_json(r.gaps)},
          {"warnings", warnings_json(r.warnings)},
          {"main", path_json(r.main_path)},
          {"aux", path_json(r.aux_path)}};
}

std::vector<Waypoint> waypoints_from_json(const json& table) {
  // Plans stored before 2026-12-25 have no clearance column: their points were not raised.
  const auto& cols = waypoint_columns();
  const json old_cols(std::vector<std::string>(cols.begin(), cols.end() - 1));
  const json columns = table.is_object() ? table.value("columns", json()) : json();
  const bool current = columns == json(cols);
  if ((!current && columns != old_cols) || !table.contains("rows") || !table["rows"].is_array())
    throw PlanError("invalid_plan", "not a trajectory table with the waypoint columns");
  const size_t width = columns.size();
  std::vector<Waypoint> out;
  out.reserve(table["rows"].size());
  for (const auto& r : table["rows"]) {
    if (!r.is_array() || r.size() != width)
      throw PlanError("invalid_plan", "a trajectory row has the wrong number of columns");
    Waypoint w;
    w.position_mm = {r[0].get<double>(), r[1].get<double>(), r[2].get<double>()};
    w.orientation = Eigen::Quaterniond(r[3].get<double>(), r[4].get<double>(), r[5].get<double>(),
                                       r[6].get<double>())
                        .normalized();
    w.phi_rad = r[7].get<double>();
    w.alpha = r[8].get<double>();
    w.turn = r[9].get<int>();
    w.progress = r[10].get<double>();
    if (current) w.clearance_mm = r[11].get<double>();
    out.push_back(w);
  }
  return out;
}

}  // namespace cranio::planning
