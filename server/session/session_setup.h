// Turning a session request, the stored plan and registration, and what the hardware says of
// itself into a session setup: pure logic, no HTTP, no locks, unit-tested on its own
// (tests/unit/session_setup_test.cc). Every refusal is a CodedError (422) naming the field.
//
// The overrides — a hand-typed T_base_model, accept_poor_registration, no registration at all —
// are a simulator's conveniences. On real hardware they need an admin, and the manager audits
// each one as its own action ("session.override").
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "planning/plan_types.h"
#include "plugin_host/plugin_host.h"
#include "session/control_loop.h"
#include "store/catalog_store.h"

namespace cranio::session {

using nlohmann::json;

// Everything a live session needs, built by build_setup() and finished by the manager.
struct SessionSetup {
  int64_t id = 0;
  const plugins::LoadedPlugin* hardware = nullptr;
  std::string hardware_config;
  const plugins::LoadedPlugin* perception = nullptr;  // null: none (open loop)
  std::string perception_config;
  const plugins::LoadedPlugin* executor = nullptr;
  json executor_params;                                 // the executor plugin's load() parameters
  std::vector<planning::Waypoint> main_path, aux_path;  // model frame
  Eigen::Isometry3d T_base_model = Eigen::Isometry3d::Identity();
  bool simulated = false;  // the hardware said so (describe)
  double depth_margin_mm = 0.5;
  LoopLimits limits;
  LoopOptions options;
  std::filesystem::path recording_file;
  json recording_metadata = json::object();
};

// The body of POST /api/v1/sessions, checked for shape and range.
struct SessionRequest {
  int64_t plan_id = 0;
  std::optional<int64_t> registration_id;
  std::optional<Eigen::Isometry3d> T_base_model;  // typed by hand: an override
  bool accept_poor_registration = false;          // an override
  std::string hardware = "sim", executor = "projection";
  std::string perception = "cma";  // empty: none (open loop only)
  json hardware_config = json::object(), perception_config = json::object();
  json executor_params = json::object();  // with v_set_mm_s, v_safe_mm_s, xi_safe folded in
  LoopLimits limits;                      // depth floor and joint limits are set later
  bool budget_given = false;              // limits.plugin_budget_ms came from the request
  double depth_margin_mm = 0.5;
  bool realtime = true;
  double speed = 1.0;
};
SessionRequest parse_session_request(const json& body);

// What the stores hold for the request.
struct SessionSources {
  server::PlanRow plan;
  json plan_result;  // the planner's stored result (main, aux, frame, request)
  server::ModelRow model;
  std::optional<server::RegistrationRow> registration;
};

// What the hardware instance said about itself (CranioHardwareApi.describe).
struct HardwareInfo {
  bool simulated = false;
  std::optional<Eigen::Isometry3d> T_base_model_true;  // a simulator's truth
  std::optional<Eigen::Isometry3d> T_flange_tcp;       // the tool it carries, if it says
};
HardwareInfo parse_hardware_info(const std::string& describe_json);

// Where the model is for this session, and how that was decided.
struct Placement {
  Eigen::Isometry3d T_base_model = Eigen::Isometry3d::Identity();
  std::string source;                  // "registration", "manual" or "simulated_truth"
  std::vector<std::string> overrides;  // "T_base_model", "accept_poor_registration", …
  std::vector<std::string> warnings;
};
// Throws CodedError: no placement at all, a registration of another model, an unacceptable or
// degenerate registration without the override, an override on real hardware by a non-admin.
Placement place_model(const SessionRequest& request, const SessionSources& sources,
                      const HardwareInfo& hardware, bool caller_is_admin);

// The named plugins exist with the right kinds, and the executor has the perception it needs.
// (Called by build_setup too; the manager calls it first, before it reserves the robot.)
void check_plugins(const SessionRequest& request, const plugins::PluginHost& plugins);

// The setup minus the depth floor (which needs the loaded executor's limits): plugins,
// trajectories, executor parameters (with the plan's n̂), limits, options.
SessionSetup build_setup(const SessionRequest& request, const SessionSources& sources,
                         const Placement& placement, const HardwareInfo& hardware,
                         const plugins::PluginHost& plugins,
                         const std::vector<double>& joint_limit_rad);

// The depth guard: the deepest planned point along n̂ (base frame), less how far the executor
// may go below T_aux, less the margin.
void set_depth_floor(SessionSetup* setup, double max_depth_below_aux_mm, double margin_mm);

// The plan's window in the model frame, for the cell context.
struct PlannedWindow {
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero(), axis = Eigen::Vector3d::UnitZ();
  double radius_mm = 10;
};
PlannedWindow planned_window(const json& plan_result);

}  // namespace cranio::session
