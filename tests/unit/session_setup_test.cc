// The session setup builder without a server: a request, the stored plan and registration,
// and what the hardware says of itself become a setup — or a refusal naming the field. The
// simulator's conveniences (no registration, a typed T_base_model, accepting a poor
// registration) stay with the simulator unless an admin takes them, and are reported.
#include "session/session_setup.h"

#include <gtest/gtest.h>

#include "phantom/phantom_skull.h"
#include "planning/plan_json.h"
#include "planning/planner.h"
#include "util/coded_error.h"

namespace cranio::session {
namespace {

json identity_rows(double tx = 550, double ty = 0, double tz = 150) {
  return json::array({{1, 0, 0, tx}, {0, 1, 0, ty}, {0, 0, 1, tz}, {0, 0, 0, 1}});
}

class SessionSetupTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const phantom::PhantomSkull skull{phantom::PhantomParams{}};
    planning::PlanRequest req;
    req.center_mm = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
    req.radius_mm = 3;
    req.depth_per_turn_mm = 1.5;
    plan_json_ = planning::result_to_json(planning::plan(skull.mesh(), req), req);
    host_ = std::make_unique<plugins::PluginHost>(std::filesystem::temp_directory_path());
    for (const char* so : {"hardware_sim.so", "perception_cma.so", "executor_projection.so",
                           "executor_open_loop.so"})
      ASSERT_TRUE(host_->load_file(std::string(CRANIO_PLUGIN_DIR) + "/" + so)) << so;
  }
  static void TearDownTestSuite() { host_.reset(); }

  SessionSources sources(std::optional<json> registration_result = std::nullopt) const {
    SessionSources s;
    s.plan.id = 7;
    s.plan.model_id = 3;
    s.plan_result = plan_json_;
    s.model.id = 3;
    s.model.name = "skull.stl";
    s.model.kind = "mesh";
    if (registration_result) {
      server::RegistrationRow r;
      r.id = 11;
      r.model_id = 3;
      r.result = *registration_result;
      s.registration = r;
    }
    return s;
  }
  static json good_registration() {
    return {
        {"acceptable", true}, {"T_base_model", identity_rows(551)}, {"warnings", json::array()}};
  }
  // The field a CodedError names, or "" when nothing was thrown.
  template <typename F>
  static std::string refused_field(F&& f) {
    try {
      f();
    } catch (const CodedError& e) {
      return e.details().value("field", std::string("?"));
    }
    return "";
  }

  static inline json plan_json_;
  static inline std::unique_ptr<plugins::PluginHost> host_;
};

TEST_F(SessionSetupTest, RefusalsNameTheField) {
  EXPECT_EQ(refused_field([] { parse_session_request(json::object()); }), "plan_id");
  EXPECT_EQ(refused_field([] { parse_session_request(json::array()); }), "body");
  EXPECT_EQ(refused_field([] {
              parse_session_request({{"plan_id", 1}, {"colour", "red"}});
            }),
            "colour");
  EXPECT_EQ(refused_field([] {
              parse_session_request({{"plan_id", 1}, {"speed", 500}});
            }),
            "speed");
  EXPECT_EQ(refused_field([] {
              parse_session_request({{"plan_id", 1}, {"limits", {{"max_force_n", -3}}}});
            }),
            "limits.max_force_n");
  EXPECT_EQ(refused_field([] {
              parse_session_request({{"plan_id", 1}, {"limits", {{"plugin_budget_ms", 1e9}}}});
            }),
            "limits.plugin_budget_ms");
  EXPECT_EQ(refused_field([] {
              parse_session_request({{"plan_id", 1}, {"realtime", "yes"}});
            }),
            "realtime");
  EXPECT_EQ(refused_field([] {
              parse_session_request({{"plan_id", 1}, {"T_base_model", {{1, 2}, {3, 4}}}});
            }),
            "T_base_model");
}

TEST_F(SessionSetupTest, ARegistrationPlacesTheModel) {
  const auto req = parse_session_request({{"plan_id", 7}, {"registration_id", 11}});
  const auto p = place_model(req, sources(good_registration()), HardwareInfo{}, false);
  EXPECT_EQ(p.source, "registration");
  EXPECT_TRUE(p.overrides.empty());
  EXPECT_NEAR(p.T_base_model.translation().x(), 551, 1e-9);
}

TEST_F(SessionSetupTest, RealHardwareNeedsARegistration) {
  const auto req = parse_session_request({{"plan_id", 7}, {"hardware", "fri"}});
  EXPECT_EQ(refused_field([&] { place_model(req, sources(), HardwareInfo{}, true); }),
            "registration_id");
}

TEST_F(SessionSetupTest, OverridesOnRealHardwareAreForAnAdminOnly) {
  const auto typed = parse_session_request(
      {{"plan_id", 7}, {"hardware", "fri"}, {"T_base_model", identity_rows()}});
  EXPECT_EQ(refused_field([&] { place_model(typed, sources(), HardwareInfo{}, false); }),
            "T_base_model");
  const auto by_admin = place_model(typed, sources(), HardwareInfo{}, true);
  EXPECT_EQ(by_admin.source, "manual");
  EXPECT_EQ(by_admin.overrides, std::vector<std::string>{"T_base_model"});

  json poor = good_registration();
  poor["acceptable"] = false;
  const auto accept = parse_session_request({{"plan_id", 7},
                                             {"hardware", "fri"},
                                             {"registration_id", 11},
                                             {"accept_poor_registration", true}});
  EXPECT_EQ(refused_field([&] { place_model(accept, sources(poor), HardwareInfo{}, false); }),
            "accept_poor_registration");
  EXPECT_EQ(place_model(accept, sources(poor), HardwareInfo{}, true).overrides,
            std::vector<std::string>{"accept_poor_registration"});
}

TEST_F(SessionSetupTest, ASimulatorMayUseItsTruthAndOverridesWhichAreReported) {
  HardwareInfo sim;
  sim.simulated = true;
  sim.T_base_model_true = Eigen::Isometry3d(Eigen::Translation3d(550, 0, 150));
  const auto none = place_model(parse_session_request({{"plan_id", 7}}), sources(), sim, false);
  EXPECT_EQ(none.source, "simulated_truth");
  EXPECT_FALSE(none.warnings.empty());
  const auto typed =
      place_model(parse_session_request({{"plan_id", 7}, {"T_base_model", identity_rows()}}),
                  sources(), sim, false);
  EXPECT_EQ(typed.overrides, std::vector<std::string>{"T_base_model"});
}

TEST_F(SessionSetupTest, APoorOrDegenerateRegistrationIsRefused) {
  json poor = good_registration();
  poor["acceptable"] = false;
  const auto req = parse_session_request({{"plan_id", 7}, {"registration_id", 11}});
  EXPECT_EQ(refused_field([&] { place_model(req, sources(poor), HardwareInfo{}, true); }),
            "registration_id");
  json degenerate = good_registration();
  degenerate["degenerate"] = true;
  HardwareInfo sim;
  sim.simulated = true;
  // Not even a simulator takes a degenerate registration without asking for it.
  EXPECT_EQ(refused_field([&] { place_model(req, sources(degenerate), sim, true); }),
            "registration_id");
  json other = good_registration();
  auto s = sources(other);
  s.registration->model_id = 4;
  EXPECT_EQ(refused_field([&] { place_model(req, s, HardwareInfo{}, true); }), "registration_id");
}

TEST_F(SessionSetupTest, TheSetupCarriesThePlanTheLimitsAndOnlyASimulatorHurries) {
  const auto req = parse_session_request(
      {{"plan_id", 7}, {"registration_id", 11}, {"v_set_mm_s", 3}, {"speed", 10}});
  HardwareInfo sim;
  sim.simulated = true;
  const auto src = sources(good_registration());
  const auto placement = place_model(req, src, sim, false);
  const std::vector<double> joints(7, 2.9);
  const auto setup = build_setup(req, src, placement, sim, *host_, joints);
  EXPECT_EQ(setup.hardware->name, "sim");
  EXPECT_EQ(setup.perception->name, "cma");
  EXPECT_EQ(setup.executor->name, "projection");
  EXPECT_FALSE(setup.main_path.empty());
  EXPECT_FALSE(setup.aux_path.empty());
  EXPECT_EQ(setup.executor_params["v_set_mm_s"], 3);
  EXPECT_TRUE(setup.executor_params.contains("n_model"));
  EXPECT_EQ(setup.limits.joint_limit_rad.size(), 7u);
  EXPECT_DOUBLE_EQ(setup.options.speed, 10);
  EXPECT_DOUBLE_EQ(setup.limits.plugin_budget_ms, 1000) << "a simulator's default budget";
  EXPECT_TRUE(setup.limits.budget_on_thread_cpu) << "a simulator's budget is CPU time";
  EXPECT_DOUBLE_EQ(setup.limits.hang_wall_ms, 10'000);
  EXPECT_EQ(
      refused_field([&] { build_setup(req, src, placement, HardwareInfo{}, *host_, joints); }),
      "speed");
  const auto unknown = parse_session_request({{"plan_id", 7}, {"executor", "nope"}});
  EXPECT_EQ(refused_field([&] { build_setup(unknown, src, placement, sim, *host_, joints); }),
            "executor");
}

TEST_F(SessionSetupTest, TheDepthFloorSitsBelowTheDeepestPointByTheSearchDepthAndMargin) {
  const auto req = parse_session_request({{"plan_id", 7}, {"registration_id", 11}});
  const auto src = sources(good_registration());
  HardwareInfo sim;
  sim.simulated = true;
  const auto placement = place_model(req, src, sim, false);
  auto setup = build_setup(req, src, placement, sim, *host_, std::vector<double>(7, 2.9));
  double deepest = 1e9;
  for (const auto* path : {&setup.main_path, &setup.aux_path})
    for (const auto& w : *path)
      deepest =
          std::min(deepest, (setup.T_base_model * w.position_mm).dot(setup.limits.depth_axis));
  set_depth_floor(&setup, 1.0, 0.5);
  EXPECT_NEAR(setup.limits.depth_floor_mm, deepest - 1.5, 1e-9);
  set_depth_floor(&setup, -4, 0.5);  // a negative search depth is no depth
  EXPECT_NEAR(setup.limits.depth_floor_mm, deepest - 0.5, 1e-9);
}

TEST_F(SessionSetupTest, WhatTheHardwareSaysOfItself) {
  EXPECT_FALSE(parse_hardware_info("").simulated);
  EXPECT_FALSE(parse_hardware_info("not json").simulated);
  const auto sim = parse_hardware_info(
      json{{"simulated", true}, {"T_base_model_true", identity_rows(1, 2, 3)}}.dump());
  EXPECT_TRUE(sim.simulated);
  ASSERT_TRUE(sim.T_base_model_true);
  EXPECT_NEAR(sim.T_base_model_true->translation().z(), 3, 1e-12);
}

}  // namespace
}  // namespace cranio::session
