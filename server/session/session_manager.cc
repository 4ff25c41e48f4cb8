#include "session/session_manager.h"

#include "json_transform.h"
#include "log.h"
#include "planning/plan_json.h"
#include "robot/cell_layout.h"
#include "session/session_setup.h"
#include "session/tool_twist_setup.h"
#include "util/coded_error.h"
#include "util/hash.h"

namespace cranio::server {
namespace {

using session::LiveSession;

// Keeps the robot reserved while a session arms; gives it back however arming ends.
class ArmingGuard {
 public:
  ArmingGuard(std::mutex& m, bool& flag) : m_(m), flag_(flag) {}
  ~ArmingGuard() {
    std::lock_guard lock(m_);
    flag_ = false;
  }

 private:
  std::mutex& m_;
  bool& flag_;
};

std::string describe(plugins::PluginInstance& hw) {
  const CranioHardwareApi* api = hw.hardware();
  if (api->struct_size < offsetof(CranioHardwareApi, describe) + sizeof api->describe ||
      !api->describe)
    return "";
  CranioBuffer b{nullptr, 0};
  CranioError err{};
  if (api->describe(hw.get(), &b, &err) != CRANIO_OK)
    throw CodedError("validation_failed",
                     "hardware: " + hw.plugin().name + " could not describe itself: " + err.message,
                     {{"field", "hardware"}});
  return hw.take(b);
}

json warnings_json(const std::vector<std::string>& w) {
  json out = json::array();
  for (const auto& s : w) out.push_back(s);
  return out;
}

}  // namespace

SessionManager::SessionManager(storage::Database& db, storage::BlobStore& blobs,
                               plugins::PluginHost& plugins, ModelCache& models,
                               CatalogStore& catalog, std::filesystem::path data_dir,
                               CellDescription cell, const RobotLease* robot_lease)
    : db_(db),
      blobs_(blobs),
      plugins_(plugins),
      models_(models),
      catalog_(catalog),
      recordings_dir_(data_dir / "recordings"),
      cell_(std::move(cell)),
      robot_lease_(robot_lease),
      store_(db, robot_lease->robot_id()) {
  store_.close_interrupted();
  snapshot_.store(std::make_shared<const Snapshot>());
  if (!cell_.ok()) log::error("cell.missing", {{"reason", cell_.problem}});
  janitor_thread_ = std::thread([this] { janitor(); });
}

SessionManager::~SessionManager() {
  stopping_ = true;
  if (janitor_thread_.joinable()) janitor_thread_.join();
  std::map<int64_t, std::shared_ptr<LiveSession>> all;
  {
    std::lock_guard lock(mutex_);
    all.swap(sessions_);
    ended_.clear();
    snapshot_.store(std::make_shared<const Snapshot>());
  }
  for (auto& [id, s] : all)
    if (!s->ended()) s->abort("craniod is stopping");
  all.clear();  // joins each pump: they finish their records first
}

void SessionManager::publish() {
  auto snap = std::make_shared<Snapshot>();
  for (const auto& [id, s] : sessions_) snap->push_back(s);
  snapshot_.store(std::move(snap), std::memory_order_release);
}

void SessionManager::reap() {
  bool changed = false;
  for (auto it = sessions_.begin(); it != sessions_.end();)
    if (it->second->ended()) {
      ended_.push_back(std::move(it->second));
      it = sessions_.erase(it);
      changed = true;
    } else {
      ++it;
    }
  // Keep the last few ended ones alive a little (a subscriber may still hold the pointer).
  while (ended_.size() > 4) ended_.erase(ended_.begin());
  if (changed) publish();
}

void SessionManager::janitor() {
  while (!stopping_.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const auto snap = snapshot_.load(std::memory_order_acquire);
    for (const auto& s : *snap)
      if (s->estop_latched() && !s->started() && !s->ended()) s->settle();
  }
}

std::shared_ptr<LiveSession> SessionManager::live(int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second->ended()) return nullptr;
  return it->second;
}

session::SessionSources SessionManager::load_sources(const session::SessionRequest& r) {
  session::SessionSources src;
  auto plan = catalog_.plan(r.plan_id);
  if (!plan) invalid_field("plan_id", "refers to no plan");
  src.plan = *plan;
  auto model = catalog_.model(plan->model_id);
  if (!model) invalid_field("plan_id", "refers to a plan whose model is gone");
  src.model = *model;
  // The plan drives the robot: its stored bytes must be the ones that were planned.
  const std::string bytes = blobs_.read(plan->result_hash);
  if (sha256_hex(bytes) != plan->result_hash)
    throw ApiError(http::status::conflict, "plan_corrupt",
                   "plan " + std::to_string(plan->id) +
                       ": the stored result does not match its hash (the blob store is damaged); "
                       "plan again",
                   {{"plan_id", plan->id}});
  src.plan_result = json::parse(bytes, nullptr, false);
  if (!src.plan_result.is_object())
    throw ApiError(http::status::conflict, "plan_corrupt",
                   "plan " + std::to_string(plan->id) + ": the stored result is not JSON");
  if (r.registration_id) {
    src.registration = catalog_.registration(*r.registration_id);
    if (!src.registration) invalid_field("registration_id", "refers to no registration");
  }
  return src;
}

void SessionManager::reserve_robot() {
  std::unique_lock lock(mutex_);
  reap();
  // A session whose record already says it ended may still be releasing its devices (the
  // hardware's stop, its connection): the robot is free a moment later. Wait for that, briefly
  // (this runs on a worker, never the I/O thread), instead of refusing a caller who read
  // "aborted".
  for (int i = 0; i < 300; ++i) {
    bool closing = false;
    for (const auto& [id, s] : sessions_) {
      const std::string st = s->state();
      closing = closing || st == "done" || st == "aborted" || st == "fault";
    }
    if (!closing) break;
    lock.unlock();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    lock.lock();
    reap();
  }
  if (const auto lost = robot_lease_->lost())
    throw ApiError(http::status::conflict, "robot_lease_lost", *lost,
                   {{"robot_id", robot_lease_->robot_id()}});
  if (arming_)
    throw ApiError(http::status::conflict, "session_arming",
                   "another session is being armed on this robot (one robot, one session)");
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
  arming_ = true;
}

// The registration's (or a typed) T_base_model, before placement checks it; identity if none.
Eigen::Isometry3d SessionManager::believed_pose(const session::SessionRequest& request,
                                                const session::SessionSources& src) {
  if (src.registration && src.registration->result.contains("T_base_model"))
    return rigid_from_json(src.registration->result["T_base_model"], "registration.T_base_model");
  return request.T_base_model.value_or(Eigen::Isometry3d::Identity());
}

void SessionManager::set_cell(plugins::PluginInstance& hardware,
                              const Eigen::Isometry3d& T_base_model,
                              const session::SessionSources& src, double tool_twist_rad) {
  const CranioHardwareApi* api = hardware.hardware();
  if (api->struct_size < offsetof(CranioHardwareApi, set_cell) + sizeof api->set_cell ||
      !api->set_cell)
    return;  // a 1.0 plugin: it works without (a real robot needs no model)
  const auto mesh = models_.get(src.model.mesh_hash);
  const CranioMesh surface{mesh->vertices_mm.data(), mesh->vertices_mm.size() / 3,
                           mesh->triangles.data(), mesh->triangles.size() / 3};
  const session::PlannedWindow window = session::planned_window(src.plan_result);
  json model_info = src.model.info;
  model_info.erase("patient");  // a plugin (maybe a third party's) gets no PHI
  const std::string model_json = model_info.dump();
  CranioCellContext cell{};
  cell.struct_size = sizeof cell;
  cell.model_kind = src.model.info.contains("phantom") ? CRANIO_MODEL_PHANTOM
                    : src.model.kind == "ct"           ? CRANIO_MODEL_CT
                                                       : CRANIO_MODEL_MESH;
  cell.model_id = src.model.id;
  cell.model_name = src.model.name.c_str();
  cell.model_json = model_json.c_str();
  cell.surface = &surface;
  CranioVolume volume{};
  std::shared_ptr<const geometry::ScalarVolume> voxels;
  if (src.model.kind == "ct") {
    // A DICOM or NIfTI model imported before CT volumes were read in the patient frame has its
    // mesh (and plans) in another frame than its voxels would now be: milling it would cut
    // bone the plan never saw.
    if (ct_frame_outdated(src.model))
      throw ApiError(http::status::conflict, "model_frame_outdated",
                     "model " + std::to_string(src.model.id) +
                         " was imported before CT volumes were read in the patient frame "
                         "(2026-12-18): upload its file again and plan on the new model");
    try {
      voxels = models_.volume(src.model.source_hash, src.model.name,
                              src.model.import_options.value("series_uid", std::string()));
    } catch (const CodedError& e) {
      throw ApiError(
          http::status::conflict, "model_unreadable",
          "model " + std::to_string(src.model.id) + ": its CT cannot be read again: " + e.what());
    }
    volume.values = voxels->values.data();
    for (int k = 0; k < 3; ++k) {
      volume.dims[k] = voxels->dims[size_t(k)];
      volume.origin_mm[k] = voxels->origin_mm[k];
      volume.spacing_mm[k] = voxels->spacing_mm[k];
      for (int c = 0; c < 3; ++c) volume.direction[3 * k + c] = voxels->direction(k, c);
    }
    cell.volume = &volume;
  }
  for (int i = 0; i < 3; ++i) {
    cell.window_center_mm[i] = window.center_mm[i];
    cell.window_axis[i] = window.axis[i];
  }
  cell.window_radius_mm = window.radius_mm;
  try {
    const auto main = planning::waypoints_from_json(src.plan_result.at("main"));
    if (main.empty()) throw std::invalid_argument("no waypoints");
    const auto& w = main.front();
    const Eigen::Quaterniond q = w.orientation * Eigen::Quaterniond(Eigen::AngleAxisd(
                                                     tool_twist_rad, Eigen::Vector3d::UnitY()));
    cell.first_tool_pose = {{w.position_mm.x(), w.position_mm.y(), w.position_mm.z()},
                            {q.w(), q.x(), q.y(), q.z()}};
  } catch (const std::exception& e) {
    throw CodedError("plan_corrupt", std::string("the stored plan's T_main: ") + e.what());
  }
  const Eigen::Matrix4d M = T_base_model.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) cell.T_base_model[4 * r + c] = M(r, c);
  cell.robot_urdf = cell_.urdf_text.c_str();
  CranioError err{};
  if (api->set_cell(hardware.get(), &cell, &err) != CRANIO_OK)
    invalid_field("hardware", hardware.plugin().name + " cannot work on model " +
                                  std::to_string(src.model.id) + " ('" + src.model.name +
                                  "'): " + err.message);
}

SessionManager::Created SessionManager::create(const json& body, const Caller& caller) {
  const session::SessionRequest request = session::parse_session_request(body);
  const session::SessionSources sources = load_sources(request);
  session::check_plugins(request, plugins_);
  if (!cell_.ok())
    throw ApiError(http::status::service_unavailable, "robot_description_missing",
                   cell_.problem + ": without joint limits no session may arm");
  const auto* hw_plugin = plugins_.find(request.hardware);
  // Before the robot is reserved (and its lease judged): an e-stop or a lease fence from here
  // on closes this session when it arms.
  const uint64_t generation = estop_generation_.load(std::memory_order_acquire);
  reserve_robot();
  ArmingGuard guard(mutex_, arming_);

  std::unique_ptr<plugins::PluginInstance> hardware;
  try {
    hardware =
        std::make_unique<plugins::PluginInstance>(*hw_plugin, request.hardware_config.dump());
  } catch (const plugins::PluginError& e) {
    invalid_field("hardware_config", e.what());
  }
  // The cell first (a simulator places its true skull by the window), then what the hardware
  // says of itself, then where the model is.
  const Eigen::Isometry3d believed = believed_pose(request, sources);
  set_cell(*hardware, believed, sources, 0.0);
  const session::HardwareInfo info = session::parse_hardware_info(describe(*hardware));
  session::Placement placement = session::place_model(request, sources, info, caller.admin);
  session::SessionSetup setup =
      session::build_setup(request, sources, placement, info, plugins_, cell_.joint_limit_rad);
  // Where the plan's turn about the tool axis would bring a joint near its limit, the paths
  // turn; the hardware is told the turned start (set_cell again, still before start()).
  // (A plugin older than ABI 1.3 takes its cell context once: its sessions keep the plan's turn.)
  const bool may_turn = hardware->plugin().abi_minor >= 3;
  const robot::ToolTwist twist =
      may_turn ? session::turn_tool_for_joint_margins(
                     &setup, cell_.urdf_text, info.T_flange_tcp.value_or(robot::spindle_tool(150)),
                     session::planned_window(sources.plan_result).center_mm)
               : robot::ToolTwist{};
  if (twist.psi_rad != 0) set_cell(*hardware, believed, sources, twist.psi_rad);
  if (const std::string w = session::tool_twist_warning(twist); !w.empty())
    placement.warnings.push_back(w);
  setup.recording_metadata["tool_twist"] = session::tool_twist_json(twist);
  setup.options.tool_twist_rad = twist.psi_rad;

  json stored = body;
  stored["executor_params"] = setup.executor_params;
  stored["T_base_model"] = rigid_to_json(setup.T_base_model);  // the UI draws the tool with it
  stored["placement"] = placement.source;
  stored["overrides"] = placement.overrides;
  stored["simulated"] = info.simulated;
  stored["tool_twist"] = session::tool_twist_json(twist);
  setup.id = store_.create(request.plan_id, request.registration_id, stored, caller.token_id);
  setup.recording_file = recordings_dir_ / ("session-" + std::to_string(setup.id) + ".crec");
  auto live =
      std::make_shared<LiveSession>(std::move(setup), std::move(hardware), store_, navigation_);
  {
    std::lock_guard lock(mutex_);
    sessions_[live->id()] = live;
    publish();  // from here an e-stop reaches it, also while its hardware starts
  }
  arm(*live, generation);
  Created out;
  out.session = *store_.get(live->id());
  out.session["warnings"] = warnings_json(placement.warnings);
  out.overrides = placement.overrides;
  return out;
}

// Arms a published session; an e-stop before or during arming closes it (409 estopped), a
// plugin's refusal too (422 arming_failed). Either way the record says why.
void SessionManager::arm(LiveSession& live, uint64_t generation) {
  if (estop_generation_.load() != generation) live.estop();
  auto refuse_estopped = [&] {
    throw ApiError(http::status::conflict, "estopped",
                   "an emergency stop came while the session was arming: it is closed",
                   {{"session_id", live.id()}});
  };
  try {
    live.arm();
  } catch (const std::exception& e) {
    const bool estopped = live.estop_latched();
    live.abort(estopped ? "emergency stop while arming" : "arming failed");
    try {
      store_.finish(
          live.id(), "aborted",
          std::string(estopped ? "emergency stop while arming: " : "arming failed: ") + e.what(),
          nullptr, json::object(), "");
    } catch (const std::exception&) {
    }
    if (estopped) refuse_estopped();
    throw ApiError(http::status::unprocessable_entity, "arming_failed",
                   std::string("the session could not be armed: ") + e.what(),
                   {{"session_id", live.id()}});
  }
  if (live.estop_latched()) {
    live.settle();
    refuse_estopped();
  }
}

json SessionManager::command(int64_t id, const std::string& what) {
  std::shared_ptr<LiveSession> s = live(id);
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
    // A fault is acknowledged at its robot, by someone who has checked that patient and cell.
    const std::string robot = record->value("robot_id", "");
    if (!robot.empty() && robot != robot_lease_->robot_id())
      throw ApiError(http::status::conflict, "other_robot",
                     "session " + std::to_string(id) + " faulted on robot '" + robot +
                         "': acknowledge it through that robot's craniod, not '" +
                         robot_lease_->robot_id() + "'",
                     {{"robot_id", robot}});
    store_.add_event(id, {0, 0, 0, "fault_acknowledged", json::object(), ""});
    store_.set_state(id, "aborted",
                     "fault acknowledged: " + (*record)["reason"].get<std::string>());
  } else if (!s) {
    refuse("it is not live");
  } else if (what == "start") {
    if (s->started()) refuse("already started");
    if (const auto lost = robot_lease_->lost())
      throw ApiError(http::status::conflict, "robot_lease_lost", *lost,
                     {{"robot_id", robot_lease_->robot_id()}});
    try {
      s->start();
    } catch (const std::logic_error& e) {
      refuse(e.what());
    }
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
  const auto t0 = std::chrono::steady_clock::now();
  estop_generation_.fetch_add(1, std::memory_order_acq_rel);
  const auto snap = snapshot_.load(std::memory_order_acquire);
  json stopped = json::array();
  for (const auto& s : *snap)
    if (!s->ended()) {
      const uint64_t cycle = s->estop();
      stopped.push_back({{"session_id", s->id()}, {"cycle", cycle}, {"started", s->started()}});
    }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return {{"stopped", stopped}, {"latched_in_us", std::round(us)}};
}

void SessionManager::shutdown(std::chrono::milliseconds wait) {
  estop_generation_.fetch_add(1, std::memory_order_acq_rel);
  const auto snap = snapshot_.load(std::memory_order_acquire);
  for (const auto& s : *snap) s->stop_now("craniod is stopping");
  for (const auto& s : *snap)
    if (!s->started()) s->abort("craniod is stopping");
  const auto until = std::chrono::steady_clock::now() + wait;
  for (const auto& s : *snap)
    while (!s->ended() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

}  // namespace cranio::server
