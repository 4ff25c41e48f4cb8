#include "session/session_manager.h"

#include <fstream>
#include <set>
#include <sstream>

#include "json_transform.h"
#include "planning/plan_json.h"
#include "robot/kinematic_chain.h"

namespace cranio::server {
namespace {

[[noreturn]] void invalid(const std::string& field, const std::string& message) {
  throw ApiError(http::status::unprocessable_entity, "validation_failed", field + ": " + message,
                 {{"field", field}});
}

double number_in(const json& body, const std::string& field, double fallback, double lo,
                 double hi) {
  if (!body.contains(field)) return fallback;
  if (!body[field].is_number()) invalid(field, "must be a number");
  const double v = body[field].get<double>();
  if (!(v >= lo && v <= hi))
    invalid(field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

const json& object_field(const json& body, const std::string& field) {
  static const json kEmpty = json::object();
  if (!body.contains(field)) return kEmpty;
  if (!body[field].is_object()) invalid(field, "must be a JSON object");
  return body[field];
}

const plugins::LoadedPlugin& plugin_named(plugins::PluginHost& host, const std::string& name,
                                          CranioPluginKind kind, const std::string& field) {
  const auto* p = host.find(name);
  if (!p || p->kind != kind)
    invalid(field, "no " + std::string(plugins::kind_name(kind)) + " plugin named '" + name +
                       "' is loaded (see GET /api/v1/plugins)");
  return *p;
}

std::string string_field(const json& body, const std::string& field, const std::string& fallback) {
  if (!body.contains(field)) return fallback;
  if (!body[field].is_string()) invalid(field, "must be a string");
  return body[field].get<std::string>();
}

std::vector<double> iiwa_joint_limits(const std::string& urdf_file) {
  std::ifstream in(urdf_file);
  if (!in) return {};
  std::ostringstream text;
  text << in.rdbuf();
  try {
    const auto chain = robot::KinematicChain::from_urdf(text.str(), "link_0", "link_ee");
    std::vector<double> out;
    for (const auto& j : chain.joints())  // 1° inside the hard limit
      out.push_back(std::min(std::abs(j.lower_rad), std::abs(j.upper_rad)) - M_PI / 180);
    return out;
  } catch (const std::exception&) {
    return {};
  }
}

}  // namespace

SessionManager::SessionManager(storage::Database& db, storage::BlobStore& blobs,
                               plugins::PluginHost& plugins, std::filesystem::path data_dir,
                               const std::string& urdf_file)
    : db_(db),
      blobs_(blobs),
      plugins_(plugins),
      recordings_dir_(data_dir / "recordings"),
      joint_limit_rad_(iiwa_joint_limits(urdf_file)),
      store_(db) {
  store_.close_interrupted();
}

SessionManager::~SessionManager() {
  std::map<int64_t, std::shared_ptr<session::LiveSession>> all;
  {
    std::lock_guard lock(mutex_);
    all.swap(sessions_);
    ended_.clear();
  }
  for (auto& [id, s] : all)
    if (!s->ended()) s->abort();
  all.clear();  // joins each pump: they finish their records first
}

void SessionManager::reap() {
  for (auto it = sessions_.begin(); it != sessions_.end();)
    if (it->second->ended()) {
      ended_.push_back(std::move(it->second));
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  // Keep the last few ended ones alive a little (a subscriber may still hold the pointer).
  while (ended_.size() > 4) ended_.erase(ended_.begin());
}

std::shared_ptr<session::LiveSession> SessionManager::live(int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second->ended()) return nullptr;
  return it->second;
}

json SessionManager::create(const json& body, std::optional<int64_t> token_id) {
  static const std::set<std::string> kKnown = {
      "plan_id",     "registration_id",   "T_base_model", "hardware",   "hardware_config",
      "perception",  "perception_config", "executor",     "v_set_mm_s", "v_safe_mm_s",
      "xi_safe",     "executor_params",   "limits",       "speed",      "realtime",
      "accept_poor_registration"};
  for (const auto& [key, value] : body.items())
    if (!kKnown.count(key)) invalid(key, "unknown field");
  if (!body.contains("plan_id") || !body["plan_id"].is_number_integer())
    invalid("plan_id", "is required (integer)");
  const int64_t plan_id = body["plan_id"].get<int64_t>();
  json warnings = json::array();

  // The plan, back from its stored result.
  struct PlanRow {
    int64_t model_id;
    std::string hash, model_name;
  };
  const auto row = db_.with([&](storage::Database& db) -> std::optional<PlanRow> {
    auto st = db.prepare(
        "SELECT p.model_id, p.result_hash, m.name FROM plans p JOIN models m ON m.id = p.model_id "
        "WHERE p.id = ?");
    st.bind(1, plan_id);
    if (!st.step()) return std::nullopt;
    return PlanRow{st.column_int64(0), st.column_text(1), st.column_text(2)};
  });
  if (!row) invalid("plan_id", "refers to no plan");
  const json plan = json::parse(blobs_.read(row->hash));
  session::SessionSetup setup;
  setup.main_path = planning::waypoints_from_json(plan["main"]);
  setup.aux_path = planning::waypoints_from_json(plan["aux"]);
  const auto& frame = plan["frame"];
  const Eigen::Vector3d n_model(frame["n"][0].get<double>(), frame["n"][1].get<double>(),
                                frame["n"][2].get<double>());
  const json origin = frame["origin_mm"];
  const double radius_mm = plan["request"].value("radius_mm", 10.0);

  // Plugins.
  const std::string hw_name = string_field(body, "hardware", "sim");
  setup.hardware = &plugin_named(plugins_, hw_name, CRANIO_KIND_HARDWARE, "hardware");
  const bool is_sim = hw_name == "sim";
  const std::string ex_name = string_field(body, "executor", "projection");
  setup.executor = &plugin_named(plugins_, ex_name, CRANIO_KIND_EXECUTOR, "executor");
  std::string pc_name = "cma";
  if (body.contains("perception"))
    pc_name = body["perception"].is_null() ? "" : string_field(body, "perception", "");
  if (!pc_name.empty() && pc_name != "none")
    setup.perception = &plugin_named(plugins_, pc_name, CRANIO_KIND_PERCEPTION, "perception");
  if (!setup.perception && ex_name != "open_loop")
    invalid("perception", "executor '" + ex_name + "' needs a perception plugin");
  setup.perception_config = object_field(body, "perception_config").dump();

  // Where the model is: a registration, an explicit transform, or (sim only) the cell's truth.
  std::optional<int64_t> registration_id;
  if (body.contains("registration_id")) {
    if (!body["registration_id"].is_number_integer())
      invalid("registration_id", "must be an integer");
    registration_id = body["registration_id"].get<int64_t>();
    const auto result = db_.with([&](storage::Database& db) -> std::optional<std::string> {
      auto st = db.prepare("SELECT result, model_id FROM registrations WHERE id = ?");
      st.bind(1, *registration_id);
      if (!st.step()) return std::nullopt;
      if (st.column_int64(1) != row->model_id) return std::string();
      return st.column_text(0);
    });
    if (!result) invalid("registration_id", "refers to no registration");
    if (result->empty())
      invalid("registration_id", "registers another model than the plan's model " +
                                     std::to_string(row->model_id));
    const json reg = json::parse(*result);
    if (!reg.value("acceptable", false) && !body.value("accept_poor_registration", false))
      invalid("registration_id",
              "registration " + std::to_string(*registration_id) +
                  " is not good enough for surgery (" + reg.value("warnings", json::array()).dump() +
                  "); register again, or set accept_poor_registration (simulation)");
    setup.T_base_model = rigid_from_json(reg["T_base_model"], "registration.T_base_model");
  } else if (body.contains("T_base_model")) {
    setup.T_base_model = rigid_from_json(body["T_base_model"], "T_base_model");
  } else if (is_sim && !object_field(body, "hardware_config").contains("base_to_model")) {
    setup.T_base_model.translation() = Eigen::Vector3d(550, 0, 150);  // the sim's default cell
    warnings.push_back(
        "no registration: the simulated cell's true model pose is used (a perfect registration)");
  } else {
    invalid("registration_id", "a registration_id or T_base_model is required");
  }

  // Hardware configuration: for the sim, its window follows the plan.
  json hw_config = json::object();
  if (is_sim) {
    hw_config["window"] = {{"center_mm", origin},
                           {"axis", {n_model.x(), n_model.y(), n_model.z()}},
                           {"radius_mm", radius_mm},
                           {"half_width_mm", std::clamp(radius_mm + 4, 3.0, 40.0)}};
    if (row->model_name.rfind("phantom", 0) != 0)
      warnings.push_back("the sim mills its phantom skull, not model '" + row->model_name +
                         "': the truth is of the phantom");
  }
  hw_config.merge_patch(object_field(body, "hardware_config"));
  setup.hardware_config = hw_config.dump();

  // Executor parameters.
  json ex = object_field(body, "executor_params");
  for (const char* k : {"v_set_mm_s", "v_safe_mm_s", "xi_safe"})
    if (body.contains(k)) ex[k] = body[k];
  ex["n_model"] = {n_model.x(), n_model.y(), n_model.z()};
  setup.executor_params = ex;

  // Safety limits; the depth floor lies below the deepest planned point by the search depth
  // and a margin.
  const json& limits = object_field(body, "limits");
  for (const auto& [key, value] : limits.items())
    if (!std::set<std::string>{"max_force_n", "max_target_speed_mm_s", "stale_cycles",
                               "depth_margin_mm", "max_delta_mm"}
             .count(key))
      invalid("limits." + key, "unknown limit");
  setup.limits.max_force_n = number_in(limits, "max_force_n", 60, 1, 500);
  setup.limits.max_target_speed_mm_s = number_in(limits, "max_target_speed_mm_s", 20, 1, 100);
  setup.limits.stale_cycles = static_cast<int>(number_in(limits, "stale_cycles", 3, 1, 100));
  setup.limits.max_delta_mm = number_in(limits, "max_delta_mm", 3, 0.1, 10);
  const double margin_mm = number_in(limits, "depth_margin_mm", 0.5, 0, 5);
  const Eigen::Vector3d n_base = setup.T_base_model.linear() * n_model;
  double deepest = std::numeric_limits<double>::infinity();
  for (const auto* path : {&setup.main_path, &setup.aux_path})
    for (const auto& w : *path) deepest = std::min(deepest, (setup.T_base_model * w.position_mm).dot(n_base));
  setup.limits.depth_axis = n_base;
  setup.limits.depth_floor_mm = deepest - ex.value("extra_depth_mm", 1.0) - margin_mm;
  setup.limits.joint_limit_rad = joint_limit_rad_;

  setup.options.realtime = body.value("realtime", true);
  if (body.contains("realtime") && !body["realtime"].is_boolean())
    invalid("realtime", "must be true or false");
  setup.options.speed = number_in(body, "speed", 1.0, 0.1, 50);
  if (!is_sim && (setup.options.speed != 1.0 || !setup.options.realtime))
    invalid("speed", "only a simulated robot may run faster than real time");

  json stored = body;
  stored["hardware_config"] = hw_config;
  stored["executor_params"] = ex;
  stored["depth_floor_mm"] = setup.limits.depth_floor_mm;
  stored["T_base_model"] = rigid_to_json(setup.T_base_model);  // the UI draws the tool with it

  std::lock_guard lock(mutex_);
  reap();
  for (const auto& [id, s] : sessions_)
    throw ApiError(http::status::conflict, "session_live",
                   "session " + std::to_string(id) + " is " + s->state() +
                       ": abort it or let it end first (one robot, one session)",
                   {{"session_id", id}});
  if (const auto faults = store_.unacknowledged_faults(); !faults.empty())
    throw ApiError(http::status::conflict, "unacknowledged_fault",
                   "session " + std::to_string(faults.front()) +
                       " ended in a fault: acknowledge it first (POST …/acknowledge)",
                   {{"session_id", faults.front()}});
  setup.id = store_.create(plan_id, registration_id, stored, token_id);
  setup.recording_file = recordings_dir_ / ("session-" + std::to_string(setup.id) + ".crec");
  setup.recording_metadata = {{"session_id", setup.id},  {"plan_id", plan_id},
                              {"model_id", row->model_id}, {"hardware", hw_name},
                              {"perception", pc_name},   {"executor", ex_name}};
  auto live = std::make_shared<session::LiveSession>(std::move(setup), store_, nullptr);
  try {
    live->arm();
  } catch (const std::exception& e) {
    const int64_t id = live->id();
    store_.finish(id, "aborted", std::string("arming failed: ") + e.what(), nullptr,
                  json::object(), "");
    throw ApiError(http::status::unprocessable_entity, "arming_failed",
                   std::string("the session could not be armed: ") + e.what(),
                   {{"session_id", id}});
  }
  sessions_[live->id()] = live;
  json out = *store_.get(live->id());
  out["warnings"] = warnings;
  return out;
}

json SessionManager::command(int64_t id, const std::string& what) {
  std::shared_ptr<session::LiveSession> s;
  {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    if (it != sessions_.end() && !it->second->ended()) s = it->second;
  }
  auto record = store_.get(id);
  if (!record)
    throw ApiError(http::status::not_found, "not_found", "no session " + std::to_string(id),
                   {{"id", id}});
  const std::string state = s ? s->state() : (*record)["state"].get<std::string>();
  auto refuse = [&](const std::string& why) {
    throw ApiError(http::status::conflict, "invalid_state",
                   "cannot " + what + " session " + std::to_string(id) + ": it is " + state +
                       (why.empty() ? "" : " (" + why + ")"),
                   {{"state", state}});
  };
  if (what == "acknowledge") {
    if (state != "fault") refuse("only a fault is acknowledged");
    store_.add_event(id, {0, 0, 0, "fault_acknowledged", json::object(), ""});
    store_.set_state(id, "aborted",
                     "fault acknowledged: " + (*record)["reason"].get<std::string>());
  } else if (!s) {
    refuse("it is not live");
  } else if (what == "start") {
    if (s->started()) refuse("already started");
    s->start();
  } else if (what == "pause") {
    if (!s->started() || state == "paused") refuse("");
    if (state == "retracting") refuse("it is retracting");
    s->pause();
  } else if (what == "resume") {
    if (state != "paused") refuse("only a paused session resumes");
    s->resume();
  } else if (what == "abort") {
    s->abort();
  } else {
    throw ApiError(http::status::not_found, "not_found", "no session command '" + what + "'");
  }
  json out = *store_.get(id);
  if (s && !s->ended()) out["state"] = s->state();
  return out;
}

json SessionManager::estop() {
  std::vector<std::shared_ptr<session::LiveSession>> live;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, s] : sessions_)
      if (!s->ended()) live.push_back(s);
  }
  json stopped = json::array();
  for (auto& s : live) stopped.push_back({{"session_id", s->id()}, {"cycle", s->estop()}});
  return {{"stopped", stopped}};
}

}  // namespace cranio::server
