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
  ASSERT_EQ(j["residual_mm"].size(), 360u);  // under the groove, every 1°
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
// With the paper's plan (the tip on the inner contour) the leaning ball exposes the dura; with
// the ball's clearance (the default) it stops on the inner surface: the flap free either way.
class SimPluginPlan : public SimPlugin, public ::testing::WithParamInterface<bool> {};

TEST_P(SimPluginPlan, DrivesAPlanEndToEndAndReportsSurgicalTruth) {
  const bool clearance = GetParam();
  const phantom::PhantomSkull skull{phantom::PhantomParams{}};
  planning::PlanRequest req;
  req.center_mm = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
  req.radius_mm = 3;
  req.depth_per_turn_mm = 1.5;
  req.ball_clearance = clearance;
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
  EXPECT_EQ(j["dura_exposed"], !clearance) << j.dump();
  EXPECT_EQ(j["flap_free"], true) << "residual max " << j["residual_max_mm"];
  EXPECT_EQ(j["dural_injury"], false) << "max penetration " << j["max_penetration_mm"];
  EXPECT_GE(j["overshoot_mm"].get<double>(), 0.0);
  if (clearance) {
    EXPECT_LT(j["residual_max_mm"].get<double>(), 0.35);
  }
}

std::string plan_name(const ::testing::TestParamInfo<bool>& p) {
  return p.param ? "BallClear" : "TipOnContour";
}
INSTANTIATE_TEST_SUITE_P(TipOrBall, SimPluginPlan, ::testing::Values(false, true), plan_name);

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
  // Reachability is known once the window is (the cell context comes before start).
  PluginInstance far(host_->loaded()[0], R"({"base_to_model": {"translation_mm": [3000, 0, 0]}})");
  EXPECT_EQ(far.hardware()->start(far.get(), &err), CRANIO_ERROR_INVALID_ARGUMENT)
      << "accepted an unreachable skull";
  EXPECT_NE(std::string(err.message).find("cannot reach"), std::string::npos) << err.message;
}

}  // namespace
}  // namespace cranio::plugins

namespace cranio::plugins {
namespace {

// The cell context decides what the sim mills: the planned CT's voxels, a two-surface mesh,
// or the phantom — and a mesh with no inner surface is refused by name.
class SimCell : public SimPlugin {
 protected:
  struct Flat {
    std::vector<double> v;
    std::vector<uint32_t> t;
    CranioMesh mesh() const { return {v.data(), v.size() / 3, t.data(), t.size() / 3}; }
  };
  static Flat flat(const geometry::TriangleMesh& m) {
    Flat f;
    for (const auto& p : m.vertices_mm) f.v.insert(f.v.end(), {p.x(), p.y(), p.z()});
    for (const auto& t : m.triangles) f.t.insert(f.t.end(), t.begin(), t.end());
    return f;
  }
  static CranioCellContext context(CranioModelKind kind, const CranioMesh* surface,
                                   const Eigen::Vector3d& centre, const char* meta = "{}") {
    CranioCellContext c{};
    c.struct_size = sizeof c;
    c.model_kind = kind;
    c.model_id = 9;
    c.model_name = "test-model";
    c.model_json = meta;
    c.surface = surface;
    for (int i = 0; i < 3; ++i) c.window_center_mm[i] = centre[i];
    c.window_axis[2] = 1;
    c.window_radius_mm = 3;
    const double T[16] = {1, 0, 0, 550, 0, 1, 0, 0, 0, 0, 1, 150, 0, 0, 0, 1};
    std::copy(T, T + 16, c.T_base_model);
    return c;
  }
  // Truth after a straight plunge through the window centre to `depth_mm` below the surface.
  nlohmann::json plunge(PluginInstance& sim, const Eigen::Vector3d& top, double depth_mm) {
    CranioError err{};
    EXPECT_EQ(sim.hardware()->start(sim.get(), &err), CRANIO_OK) << err.message;
    const Eigen::Vector3d base = Eigen::Vector3d(550, 0, 150) + top;
    double z = 20;
    for (int k = 0; k < 4000 && z > -depth_mm; ++k) {
      z -= k < 1400 ? 0.015 : 0.01;
      auto cmd = down_at(base + Eigen::Vector3d(0, 0, z));
      EXPECT_EQ(sim.hardware()->cycle(sim.get(), &cmd, &fb_, &err), CRANIO_OK) << err.message;
    }
    CranioBuffer b{nullptr, 0};
    EXPECT_EQ(sim.hardware()->truth(sim.get(), &b, &err), CRANIO_OK);
    return nlohmann::json::parse(sim.take(b));
  }
};

TEST_F(SimCell, ATwoSurfaceMeshIsMilledAsThatMesh) {
  phantom::PhantomParams params;
  params.frontal_mm = params.parietal_mm = params.temporal_mm = params.occipital_mm = 6;
  params.thickness_noise_mm = 0;
  const phantom::PhantomSkull skull(params);
  const Flat f = flat(skull.mesh());
  const CranioMesh m = f.mesh();
  const Eigen::Vector3d top = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
  PluginInstance sim(host_->loaded()[0], R"({"skull_seed": 5})");  // another phantom: unused
  const auto cell = context(CRANIO_MODEL_MESH, &m, top);
  CranioError err{};
  ASSERT_EQ(sim.hardware()->set_cell(sim.get(), &cell, &err), CRANIO_OK) << err.message;
  const auto truth = plunge(sim, top, skull.thickness_mm(Eigen::Vector3d::UnitZ()) + 2.5);
  EXPECT_EQ(truth["truth_source"]["kind"], "mesh") << truth.dump();
  EXPECT_EQ(truth["truth_source"]["model_id"], 9);
  EXPECT_TRUE(truth["dura_exposed"].get<bool>())
      << "the plunge went through the mesh's inner surface";
  EXPECT_GT(truth["removed_mm3"].get<double>(), 50.0);
}

TEST_F(SimCell, AMeshWithoutAnInnerSurfaceIsRefusedByName) {
  // The phantom's outer surface alone: half its triangles.
  const phantom::PhantomSkull skull{phantom::PhantomParams{}};
  auto mesh = skull.mesh();
  mesh.triangles.resize(mesh.triangles.size() / 2);
  const Flat f = flat(mesh);
  const CranioMesh m = f.mesh();
  PluginInstance sim(host_->loaded()[0], "");
  const auto cell = context(CRANIO_MODEL_MESH, &m, skull.outer_point_mm(Eigen::Vector3d::UnitZ()));
  CranioError err{};
  EXPECT_EQ(sim.hardware()->set_cell(sim.get(), &cell, &err), CRANIO_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(err.message).find("no inner skull surface"), std::string::npos)
      << err.message;
}

TEST_F(SimCell, ACtModelIsMilledFromItsVoxels) {
  // A synthetic CT: a 7 mm slab of bone (1500 HU) over air, 0.5 mm voxels, its bone surface at
  // z = 10 mm; the model says where its bone threshold was (the planner's iso value).
  const int nx = 40, ny = 40, nz = 60;
  std::vector<float> hu(size_t(nx) * ny * nz, -1000.0f);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double z = 0.5 * k;
        if (z >= 3 && z <= 10) hu[size_t(i + nx * (j + ny * k))] = 1500;
      }
  CranioVolume v{};
  v.values = hu.data();
  v.dims[0] = nx, v.dims[1] = ny, v.dims[2] = nz;
  v.spacing_mm[0] = v.spacing_mm[1] = v.spacing_mm[2] = 0.5;
  v.direction[0] = v.direction[4] = v.direction[8] = 1;
  const Eigen::Vector3d top(10, 10, 10);
  const CranioMesh empty{nullptr, 0, nullptr, 0};
  auto cell = context(CRANIO_MODEL_CT, &empty, top, R"({"volume": {"iso_hu": 300}})");
  cell.volume = &v;
  PluginInstance sim(host_->loaded()[0], "");
  CranioError err{};
  ASSERT_EQ(sim.hardware()->set_cell(sim.get(), &cell, &err), CRANIO_OK) << err.message;
  const auto truth = plunge(sim, top, 9.0);
  EXPECT_EQ(truth["truth_source"]["kind"], "ct") << truth.dump();
  EXPECT_EQ(truth["truth_source"]["bone_threshold"], 300.0);
  EXPECT_TRUE(truth["dura_exposed"].get<bool>()) << "through 7 mm of bone at 9 mm";
  EXPECT_NEAR(truth["max_penetration_mm"].get<double>(), 2.0, 0.6);
  // Without its voxels a CT model is refused.
  auto no_voxels = context(CRANIO_MODEL_CT, &empty, top);
  PluginInstance other(host_->loaded()[0], "");
  EXPECT_EQ(other.hardware()->set_cell(other.get(), &no_voxels, &err),
            CRANIO_ERROR_INVALID_ARGUMENT);
}

TEST_F(SimCell, APoreInsideTheBoneIsNotTheInnerSurface) {
  // The same slab with a 1 mm pore 3 mm below the surface (a diploic cavity): the truth's inner
  // surface is still the slab's underside, so a plunge to 5 mm touches no dura.
  const int nx = 40, ny = 40, nz = 60;
  std::vector<float> hu(size_t(nx) * ny * nz, -1000.0f);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double z = 0.5 * k;
        if (z >= 3 && z <= 10 && !(z > 6 && z < 7)) hu[size_t(i + nx * (j + ny * k))] = 1500;
      }
  CranioVolume v{};
  v.values = hu.data();
  v.dims[0] = nx, v.dims[1] = ny, v.dims[2] = nz;
  v.spacing_mm[0] = v.spacing_mm[1] = v.spacing_mm[2] = 0.5;
  v.direction[0] = v.direction[4] = v.direction[8] = 1;
  const Eigen::Vector3d top(10, 10, 10);
  const CranioMesh empty{nullptr, 0, nullptr, 0};
  auto cell = context(CRANIO_MODEL_CT, &empty, top, R"({"volume": {"iso_hu": 300}})");
  cell.volume = &v;
  PluginInstance sim(host_->loaded()[0], "");
  CranioError err{};
  ASSERT_EQ(sim.hardware()->set_cell(sim.get(), &cell, &err), CRANIO_OK) << err.message;
  const auto truth = plunge(sim, top, 5.0);
  EXPECT_FALSE(truth["dura_exposed"].get<bool>()) << "the pore was taken for the cavity";
}

}  // namespace
}  // namespace cranio::plugins
