#include "session/session_setup.h"

#include <set>

#include "json_transform.h"
#include "planning/plan_json.h"
#include "util/coded_error.h"

namespace cranio::session {
namespace {

double number_in(const json& body, const std::string& field, double fallback, double lo, double hi,
                 const std::string& prefix = "") {
  if (!body.contains(field)) return fallback;
  if (!body[field].is_number()) invalid_field(prefix + field, "must be a number");
  const double v = body[field].get<double>();
  if (!(v >= lo && v <= hi))
    invalid_field(prefix + field,
                  "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

const json& object_field(const json& body, const std::string& field) {
  static const json kEmpty = json::object();
  if (!body.contains(field)) return kEmpty;
  if (!body[field].is_object()) invalid_field(field, "must be a JSON object");
  return body[field];
}

std::string string_field(const json& body, const std::string& field, const std::string& fallback) {
  if (!body.contains(field)) return fallback;
  if (!body[field].is_string()) invalid_field(field, "must be a string");
  return body[field].get<std::string>();
}

bool bool_field(const json& body, const std::string& field, bool fallback) {
  if (!body.contains(field)) return fallback;
  if (!body[field].is_boolean()) invalid_field(field, "must be true or false");
  return body[field].get<bool>();
}

void parse_limits(const json& limits, SessionRequest* r) {
  static const std::set<std::string> kKnown = {
      "max_force_n",           "max_target_speed_mm_s", "max_target_angular_rate_deg_s",
      "max_tracking_error_mm", "stale_cycles",          "depth_margin_mm",
      "max_delta_mm",          "plugin_budget_ms"};
  for (const auto& [key, value] : limits.items())
    if (!kKnown.count(key)) invalid_field("limits." + key, "unknown limit");
  const std::string p = "limits.";
  LoopLimits& l = r->limits;
  l.max_force_n = number_in(limits, "max_force_n", 60, 1, 500, p);
  l.max_target_speed_mm_s = number_in(limits, "max_target_speed_mm_s", 20, 1, 100, p);
  l.max_target_angular_rate_deg_s =
      number_in(limits, "max_target_angular_rate_deg_s", 90, 1, 720, p);
  l.max_tracking_error_mm = number_in(limits, "max_tracking_error_mm", 5, 0.5, 50, p);
  l.stale_cycles = static_cast<int>(number_in(limits, "stale_cycles", 3, 1, 100, p));
  l.max_delta_mm = number_in(limits, "max_delta_mm", 3, 0.1, 10, p);
  r->budget_given = limits.contains("plugin_budget_ms");
  l.plugin_budget_ms = number_in(limits, "plugin_budget_ms", 50, 5, 5000, p);
  r->depth_margin_mm = number_in(limits, "depth_margin_mm", 0.5, 0, 5, p);
}

Eigen::Isometry3d matrix_from_rows(const json& rows, const std::string& field) {
  return server::rigid_from_json(rows, "describe." + field);
}

}  // namespace

SessionRequest parse_session_request(const json& body) {
  if (!body.is_object()) invalid_field("body", "must be a JSON object");
  static const std::set<std::string> kKnown = {
      "plan_id",         "registration_id", "T_base_model",      "hardware",
      "hardware_config", "perception",      "perception_config", "executor",
      "v_set_mm_s",      "v_safe_mm_s",     "xi_safe",           "executor_params",
      "limits",          "speed",           "realtime",          "accept_poor_registration"};
  for (const auto& [key, value] : body.items())
    if (!kKnown.count(key)) invalid_field(key, "unknown field");
  SessionRequest r;
  if (!body.contains("plan_id") || !body["plan_id"].is_number_integer())
    invalid_field("plan_id", "is required (integer)");
  r.plan_id = body["plan_id"].get<int64_t>();
  if (body.contains("registration_id")) {
    if (!body["registration_id"].is_number_integer())
      invalid_field("registration_id", "must be an integer");
    r.registration_id = body["registration_id"].get<int64_t>();
  }
  if (body.contains("T_base_model"))
    r.T_base_model = server::rigid_from_json(body["T_base_model"], "T_base_model");
  r.accept_poor_registration = bool_field(body, "accept_poor_registration", false);
  r.hardware = string_field(body, "hardware", "sim");
  r.executor = string_field(body, "executor", "projection");
  if (body.contains("perception"))
    r.perception = body["perception"].is_null() ? "" : string_field(body, "perception", "");
  if (r.perception == "none") r.perception.clear();
  r.hardware_config = object_field(body, "hardware_config");
  r.perception_config = object_field(body, "perception_config");
  r.executor_params = object_field(body, "executor_params");
  for (const char* k : {"v_set_mm_s", "v_safe_mm_s", "xi_safe"})
    if (body.contains(k)) {
      if (!body[k].is_number()) invalid_field(k, "must be a number");
      r.executor_params[k] = body[k];
    }
  parse_limits(object_field(body, "limits"), &r);
  r.realtime = bool_field(body, "realtime", true);
  r.speed = number_in(body, "speed", 1.0, 0.1, 50);
  return r;
}

HardwareInfo parse_hardware_info(const std::string& describe_json) {
  HardwareInfo info;
  if (describe_json.empty()) return info;
  const json j = json::parse(describe_json, nullptr, false);
  if (!j.is_object()) return info;  // a plugin that says nothing useful is real hardware
  info.simulated = j.value("simulated", false) == true;
  if (info.simulated && j.contains("T_base_model_true"))
    info.T_base_model_true = matrix_from_rows(j["T_base_model_true"], "T_base_model_true");
  if (j.contains("T_flange_tcp"))
    info.T_flange_tcp = matrix_from_rows(j["T_flange_tcp"], "T_flange_tcp");
  return info;
}

Placement place_model(const SessionRequest& request, const SessionSources& sources,
                      const HardwareInfo& hardware, bool caller_is_admin) {
  Placement out;
  auto override_allowed = [&](const std::string& what, const std::string& field) {
    if (!hardware.simulated && !caller_is_admin)
      invalid_field(field, what + " is a simulator's convenience: on real hardware ('" +
                               request.hardware + "') only an admin may use it (audited)");
    out.overrides.push_back(what);
  };
  if (sources.registration) {
    const auto& reg = *sources.registration;
    if (reg.model_id != sources.model.id)
      invalid_field("registration_id", "registers another model than the plan's model " +
                                           std::to_string(sources.model.id));
    const json& r = reg.result;
    if (r.value("degenerate", false)) {
      if (!request.accept_poor_registration || !hardware.simulated)
        invalid_field("registration_id", "registration " + std::to_string(reg.id) +
                                             " cannot observe every direction of the pose (" +
                                             r.value("warnings", json::array()).dump() +
                                             "): register again");
      override_allowed("accept_poor_registration", "accept_poor_registration");
    } else if (!r.value("acceptable", false)) {
      if (!request.accept_poor_registration)
        invalid_field("registration_id",
                      "registration " + std::to_string(reg.id) +
                          " is not good enough for surgery (" +
                          r.value("warnings", json::array()).dump() +
                          "); register again, or set accept_poor_registration (simulation)");
      override_allowed("accept_poor_registration", "accept_poor_registration");
    }
    out.T_base_model =
        server::rigid_from_json(r.value("T_base_model", json()), "registration.T_base_model");
    out.source = "registration";
  } else if (request.T_base_model) {
    override_allowed("T_base_model", "T_base_model");
    out.T_base_model = *request.T_base_model;
    out.source = "manual";
  } else if (hardware.simulated && hardware.T_base_model_true) {
    out.T_base_model = *hardware.T_base_model_true;
    out.source = "simulated_truth";
    out.warnings.push_back(
        "no registration: the simulated cell's true model pose is used (a perfect registration)");
  } else {
    invalid_field("registration_id",
                  "a registration_id is required for hardware '" + request.hardware + "'");
  }
  return out;
}

PlannedWindow planned_window(const json& plan_result) {
  PlannedWindow w;
  try {
    const auto& frame = plan_result.at("frame");
    const auto& o = frame.at("origin_mm");
    const auto& n = frame.at("n");
    w.center_mm = {o.at(0).get<double>(), o.at(1).get<double>(), o.at(2).get<double>()};
    w.axis = Eigen::Vector3d(n.at(0).get<double>(), n.at(1).get<double>(), n.at(2).get<double>())
                 .normalized();
    w.radius_mm = plan_result.value("request", json::object()).value("radius_mm", 10.0);
  } catch (const json::exception& e) {
    throw CodedError("plan_corrupt",
                     std::string("the stored plan has no usable frame: ") + e.what());
  }
  if (!w.center_mm.allFinite() || !w.axis.allFinite())
    throw CodedError("plan_corrupt", "the stored plan's frame is not finite");
  return w;
}

namespace {

const plugins::LoadedPlugin* plugin_named(const plugins::PluginHost& plugins,
                                          const std::string& name, CranioPluginKind kind,
                                          const std::string& field) {
  const auto* p = plugins.find(name);
  if (!p || p->kind != kind)
    invalid_field(field, "no " + std::string(plugins::kind_name(kind)) + " plugin named '" + name +
                             "' is loaded (see GET /api/v1/plugins)");
  return p;
}

}  // namespace

void check_plugins(const SessionRequest& request, const plugins::PluginHost& plugins) {
  plugin_named(plugins, request.hardware, CRANIO_KIND_HARDWARE, "hardware");
  plugin_named(plugins, request.executor, CRANIO_KIND_EXECUTOR, "executor");
  if (!request.perception.empty())
    plugin_named(plugins, request.perception, CRANIO_KIND_PERCEPTION, "perception");
  else if (request.executor != "open_loop")
    invalid_field("perception", "executor '" + request.executor + "' needs a perception plugin");
}

SessionSetup build_setup(const SessionRequest& request, const SessionSources& sources,
                         const Placement& placement, const HardwareInfo& hardware,
                         const plugins::PluginHost& plugins,
                         const std::vector<double>& joint_limit_rad) {
  check_plugins(request, plugins);
  SessionSetup setup;
  setup.hardware = plugin_named(plugins, request.hardware, CRANIO_KIND_HARDWARE, "hardware");
  setup.executor = plugin_named(plugins, request.executor, CRANIO_KIND_EXECUTOR, "executor");
  if (!request.perception.empty())
    setup.perception =
        plugin_named(plugins, request.perception, CRANIO_KIND_PERCEPTION, "perception");
  if (!hardware.simulated && (request.speed != 1.0 || !request.realtime))
    invalid_field("speed", "only a simulated robot may run faster than real time");
  setup.hardware_config = request.hardware_config.dump();
  setup.perception_config = request.perception_config.dump();
  try {
    setup.main_path = planning::waypoints_from_json(sources.plan_result.at("main"));
    setup.aux_path = planning::waypoints_from_json(sources.plan_result.at("aux"));
  } catch (const std::exception& e) {
    throw CodedError("plan_corrupt", std::string("the stored plan's trajectories: ") + e.what());
  }
  const PlannedWindow window = planned_window(sources.plan_result);
  json ex = request.executor_params;
  ex["n_model"] = {window.axis.x(), window.axis.y(), window.axis.z()};
  setup.executor_params = ex;
  setup.T_base_model = placement.T_base_model;
  setup.limits = request.limits;
  setup.limits.joint_limit_rad = joint_limit_rad;
  // A simulation shares the CPU with everything else on the machine; a real robot does not
  // wait: its budget is the request's or 50 ms (5 cycles) of wall time. A simulator's is 1 s of
  // the control thread's CPU time unless asked (a loaded machine stalls the whole simulation,
  // which is no fault of a plugin), with 10 s of wall time for a call that blocks.
  if (hardware.simulated && !request.budget_given) {
    setup.limits.plugin_budget_ms = 1000;
    setup.limits.budget_on_thread_cpu = true;
    setup.limits.hang_wall_ms = 10'000;
  }
  setup.limits.depth_axis = (placement.T_base_model.linear() * window.axis).normalized();
  setup.depth_margin_mm = request.depth_margin_mm;
  setup.options.realtime = request.realtime;
  setup.options.speed = request.speed;
  setup.simulated = hardware.simulated;
  setup.recording_metadata = {{"plan_id", sources.plan.id},   {"model_id", sources.model.id},
                              {"hardware", request.hardware}, {"perception", request.perception},
                              {"executor", request.executor}, {"placement", placement.source}};
  return setup;
}

void set_depth_floor(SessionSetup* setup, double max_depth_below_aux_mm, double margin_mm) {
  const Eigen::Vector3d n_base = setup->limits.depth_axis;
  double deepest = std::numeric_limits<double>::infinity();
  for (const auto* path : {&setup->main_path, &setup->aux_path})
    for (const auto& w : *path)
      deepest = std::min(deepest, (setup->T_base_model * w.position_mm).dot(n_base));
  setup->limits.depth_floor_mm = deepest - std::max(0.0, max_depth_below_aux_mm) - margin_mm;
}

}  // namespace cranio::session
