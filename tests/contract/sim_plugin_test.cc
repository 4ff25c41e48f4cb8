// The "sim" hardware plugin through the real host and C ABI: a straight cut through the
// phantom's vertex, feedback at cycle rate, truth at the end, and its errors.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstring>
#include <nlohmann/json.hpp>
#include <vector>

#include "phantom/phantom_skull.h"
#include "planning/planner.h"
#include "plugin_host/plugin_host.h"

namespace cranio::plugins {
namespace {

class SimPlugin : public ::testing::Test {
 protected:
  void SetUp() override {
    host_ = std::make_unique<PluginHost>(std::filesystem::temp_directory_path());
    ASSERT_TRUE(host_->load_file(std::string(CRANIO_PLUGIN_DIR) + "/hardware_sim.so"));
    wrench_.resize(6 * 16);
    audio_.resize(1024);
    fb_.struct_size = sizeof fb_;
    fb_.wrench = wrench_.data();
    fb_.wrench_capacity = 16;
    fb_.audio = audio_.data();
    fb_.audio_capacity = audio_.size();
  }
  CranioHardwareCommand down_at(const Eigen::Vector3d& p) const {
    CranioHardwareCommand c{};
    c.struct_size = sizeof c;
    c.active = 1;
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()));  // tool Y = −z
    c.T_base_tcp = {{p.x(), p.y(), p.z()}, {q.w(), q.x(), q.y(), q.z()}};
    c.feed_mm_s = 1.0;
    c.spindle_rpm = 40000;
    return c;
  }
  std::unique_ptr<PluginHost> host_;
  std::vector<double> wrench_;
  std::vector<float> audio_;
  CranioHardwareFeedback fb_{};
};

TEST_F(SimPlugin, CutsThroughTheVertexAndReportsTruth) {
  PluginInstance sim(host_->loaded()[0],
                     R"({"seed": 4, "window": {"half_width_mm": 5, "radius_mm": 4}})");
  const auto* api = sim.hardware();
  CranioError err{};
  EXPECT_EQ(api->cycle(sim.get(), nullptr, &fb_, &err), CRANIO_ERROR_NOT_READY);
  ASSERT_EQ(api->start(sim.get(), &err), CRANIO_OK) << err.message;
  const Eigen::Vector3d vertex =
      Eigen::Vector3d(550, 0, 150) +
      phantom::PhantomSkull(phantom::PhantomParams{}).outer_point_mm(Eigen::Vector3d::UnitZ());
  double z = 20;
  uint64_t sequence = 0;
  for (int k = 0; k < 2600 && z > -11; ++k) {
    z -= k < 1400 ? 0.015 : 0.01;  // approach, then 1 mm/s
    const auto cmd = down_at(vertex + Eigen::Vector3d(0, 0, z));
    ASSERT_EQ(api->cycle(sim.get(), &cmd, &fb_, &err), CRANIO_OK) << err.message;
    EXPECT_EQ(fb_.sequence, ++sequence);
    EXPECT_EQ(fb_.wrench_count, 10u);
    EXPECT_GE(fb_.audio_count, 441u);
    EXPECT_LE(fb_.audio_count, 442u);
  }
  // The measured TCP follows the command within the servo lag.
  EXPECT_LT(std::abs(fb_.T_base_tcp.position_mm[2] - (vertex.z() + z)), 1.0);
  CranioBuffer truth{nullptr, 0};
  ASSERT_EQ(api->truth(sim.get(), &truth, &err), CRANIO_OK) << err.message;
  const auto j = nlohmann::json::parse(sim.take(truth));
  EXPECT_EQ(j["dura_exposed"], true) << j.dump();
  EXPECT_GT(j["max_penetration_mm"].get<double>(), 0.5);
  EXPECT_EQ(j["dural_injury"], true) << "11 mm down on a 7 mm skull is an injury";
  // A plunge at the centre leaves the contour (radius 4 mm here) untouched: no free flap.
  ASSERT_EQ(j["residual_mm"].size(), 72u);
  EXPECT_EQ(j["flap_free"], false);
  EXPECT_GT(j["residual_mean_mm"].get<double>(), 4.0);
  EXPECT_EQ(api->safe_stop(sim.get(), &err), CRANIO_OK);
  const Eigen::Vector3d held(fb_.T_base_tcp.position_mm[0], fb_.T_base_tcp.position_mm[1],
                             fb_.T_base_tcp.position_mm[2]);
  for (int k = 0; k < 20; ++k) {
    const auto cmd = down_at(vertex + Eigen::Vector3d(0, 0, -30));
    api->cycle(sim.get(), &cmd, &fb_, &err);
  }
  const Eigen::Vector3d after(fb_.T_base_tcp.position_mm[0], fb_.T_base_tcp.position_mm[1],
                              fb_.T_base_tcp.position_mm[2]);
  EXPECT_LT((after - held).norm(), 0.5) << "after safe_stop commands are ignored";
}

// The plugin drives a real plan end to end: plan a small window on the phantom with the
// paper's planner, follow T_main then T_aux through the hardware ABI, read the truth.
TEST_F(SimPlugin, DrivesAPlanEndToEndAndReportsSurgicalTruth) {
  const phantom::PhantomSkull skull{phantom::PhantomParams{}};
  planning::PlanRequest req;
  req.center_mm = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
  req.radius_mm = 3;
  req.depth_per_turn_mm = 1.5;
  const auto plan = planning::plan(skull.mesh(), req);
  PluginInstance sim(host_->loaded()[0],
                     R"({"seed": 2, "window": {"half_width_mm": 6, "radius_mm": 3}})");
  const auto* api = sim.hardware();
  CranioError err{};
  ASSERT_EQ(api->start(sim.get(), &err), CRANIO_OK) << err.message;
  const Eigen::Vector3d base_to_model(550, 0, 150);  // the plugin's default placement
  auto command = [&](const planning::Waypoint& w) {
    CranioHardwareCommand c{};
    c.struct_size = sizeof c;
    c.active = 1;
    const Eigen::Vector3d p = base_to_model + w.position_mm;
    c.T_base_tcp = {{p.x(), p.y(), p.z()},
                    {w.orientation.w(), w.orientation.x(), w.orientation.y(), w.orientation.z()}};
    c.feed_mm_s = 4;
    c.spindle_rpm = 40000;
    return c;
  };
  // Approach the first waypoint, then walk the trajectories at ~4 mm/s (0.5 mm spacing).
  for (int k = 0; k < 150; ++k) {
    const auto c = command(plan.main_path.front());
    ASSERT_EQ(api->cycle(sim.get(), &c, &fb_, &err), CRANIO_OK) << err.message;
  }
  for (const auto* path : {&plan.main_path, &plan.aux_path})
    for (size_t i = 0; i < path->size(); ++i)
      for (int rep = 0; rep < 12; ++rep) {  // 12 cycles per 0.5 mm ≈ 4 mm/s
        const auto c = command((*path)[i]);
        ASSERT_EQ(api->cycle(sim.get(), &c, &fb_, &err), CRANIO_OK) << err.message;
      }
  CranioBuffer truth{nullptr, 0};
  ASSERT_EQ(api->truth(sim.get(), &truth, &err), CRANIO_OK);
  const auto j = nlohmann::json::parse(sim.take(truth));
  EXPECT_EQ(j["dura_exposed"], true) << j.dump();
  EXPECT_EQ(j["flap_free"], true) << "residual max " << j["residual_max_mm"];
  EXPECT_EQ(j["dural_injury"], false) << "max penetration " << j["max_penetration_mm"];
  EXPECT_GE(j["overshoot_mm"].get<double>(), 0.0);
}

TEST_F(SimPlugin, RefusesSmallBuffersAndBadConfiguration) {
  PluginInstance sim(host_->loaded()[0], R"({"window": {"half_width_mm": 4}})");
  CranioError err{};
  ASSERT_EQ(sim.hardware()->start(sim.get(), &err), CRANIO_OK);
  fb_.audio_capacity = 100;
  EXPECT_EQ(sim.hardware()->cycle(sim.get(), nullptr, &fb_, &err), CRANIO_ERROR_BUFFER_TOO_SMALL);
  EXPECT_NE(std::string(err.message).find("audio"), std::string::npos);
  EXPECT_THROW(PluginInstance(host_->loaded()[0], R"({"sed": 1})"), PluginError);
  EXPECT_THROW(
      PluginInstance(
          host_->loaded()[0],
          R"({"ct": {"file": "/nonexistent.mha"}, "window": {"center_mm": [0,0,0], "axis": [0,0,1]}})"),
      PluginError);
  EXPECT_THROW(PluginInstance(host_->loaded()[0], R"({"ct": {"file": "x.mha"}})"), PluginError);
  EXPECT_THROW(PluginInstance(host_->loaded()[0], R"({"seed": "one"})"), PluginError);
  try {
    PluginInstance far(host_->loaded()[0],
                       R"({"base_to_model": {"translation_mm": [3000, 0, 0]}})");
    FAIL() << "accepted an unreachable skull";
  } catch (const PluginError& e) {
    EXPECT_EQ(e.status(), CRANIO_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(e.what()).find("cannot reach"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cranio::plugins
