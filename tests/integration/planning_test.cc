// Models and plans over real HTTP: upload, stats, plan, trajectories, and precise 422s.
#include <fstream>
#include <sstream>

#include "geometry/mesh_io.h"
#include "phantom/phantom_skull.h"
#include "server_fixture.h"

namespace cranio::testing {
namespace {

std::string phantom_stl() {
  phantom::PhantomParams p;
  p.seed = 5;
  p.rings = 40;  // small enough for the test server's 1 MiB body limit
  p.segments = 80;
  return geometry::write_binary_stl(phantom::PhantomSkull(p).mesh());
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class PlanningTest : public ServerTest {
 protected:
  static void SetUpTestSuite() {
    ServerTest::SetUpTestSuite();
    planner_ = token_with_role("planner");
    auto r = request(port(), http::verb::post, "/api/v1/models?name=phantom.stl", planner_,
                     phantom_stl(), "application/octet-stream");
    ASSERT_EQ(r.status, 201) << r.body;
    model_id_ = r.body_json()["id"];
  }
  static json plan_body(double radius_mm = 10) {
    return {{"model_id", model_id_},  {"center_mm", {0, 0, 70}},  {"use_outer_normal", true},
            {"radius_mm", radius_mm}, {"depth_per_turn_mm", 0.6}, {"tilt_deg", 75}};
  }
  static inline std::string planner_;
  static inline int64_t model_id_ = 0;
};

TEST_F(PlanningTest, UploadReportsStatsAndTheSameBytesGiveTheSameModel) {
  auto again = request(port(), http::verb::post, "/api/v1/models?name=other-name.stl", planner_,
                       phantom_stl(), "application/octet-stream");
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.body_json()["id"], model_id_);
  auto m =
      request(port(), http::verb::get, "/api/v1/models/" + std::to_string(model_id_), planner_);
  ASSERT_EQ(m.status, 200);
  const auto j = m.body_json();
  EXPECT_EQ(j["kind"], "mesh");
  EXPECT_EQ(j["format"], "stl");
  EXPECT_EQ(j["stats"]["open_edges"], 0);
  EXPECT_EQ(j["stats"]["components"], 2);
  EXPECT_GT(j["stats"]["triangles"].get<int>(), 10000);
  auto mesh = request(port(), http::verb::get, j["mesh_href"].get<std::string>(), planner_);
  ASSERT_EQ(mesh.status, 200);
  EXPECT_EQ(mesh.header("content-type"), "model/stl");
  EXPECT_EQ(mesh.body.size(), 84u + 50u * j["stats"]["triangles"].get<size_t>());
}

TEST_F(PlanningTest, PlansAndServesBothTrajectoriesAsJsonAndCsv) {
  auto r = request(port(), http::verb::post, "/api/v1/plans", planner_, plan_body().dump());
  ASSERT_EQ(r.status, 201) << r.body;
  const auto meta = r.body_json();
  EXPECT_EQ(meta["planner"], "spiral");
  EXPECT_GT(meta["summary"]["n_turns"].get<int>(), 5);
  const std::string id = std::to_string(meta["id"].get<int64_t>());
  auto full = request(port(), http::verb::get, "/api/v1/plans/" + id, planner_).body_json();
  EXPECT_EQ(full["result"]["main"]["rows"].size(), meta["summary"]["main_waypoints"]);
  EXPECT_EQ(full["result"]["contours"]["outer"]["rows"].size(), 360u);
  auto aux =
      request(port(), http::verb::get, "/api/v1/plans/" + id + "/trajectory?which=aux", planner_);
  ASSERT_EQ(aux.status, 200);
  EXPECT_EQ(aux.body_json()["columns"][0], "x_mm");
  auto csv = request(port(), http::verb::get,
                     "/api/v1/plans/" + id + "/trajectory?which=main&format=csv", planner_);
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(csv.header("content-type"), "text/csv; charset=utf-8");
  EXPECT_EQ(csv.body.rfind("x_mm,y_mm,z_mm,qw,qx,qy,qz,phi_rad,alpha,turn,xi,clearance_mm\n", 0), 0u);
  const auto lines = std::count(csv.body.begin(), csv.body.end(), '\n');
  EXPECT_EQ(lines, meta["summary"]["main_waypoints"].get<long>() + 1);
  EXPECT_TRUE(is_error(
      request(port(), http::verb::get, "/api/v1/plans/" + id + "/trajectory?which=side", planner_),
      400, "bad_parameter"));
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/api/v1/plans/99999", planner_), 404,
                       "not_found"));
}

TEST_F(PlanningTest, BadPlanParametersAre422NamingTheField) {
  auto small = request(port(), http::verb::post, "/api/v1/plans", planner_, plan_body(1.0).dump());
  ASSERT_TRUE(is_error(small, 422, "invalid_parameter"));
  EXPECT_EQ(small.body_json()["error"]["details"]["field"], "radius_mm");
  json typo = plan_body();
  typo["radius"] = 5;
  auto t = request(port(), http::verb::post, "/api/v1/plans", planner_, typo.dump());
  ASSERT_TRUE(is_error(t, 422, "invalid_parameter"));
  EXPECT_EQ(t.body_json()["error"]["details"]["field"], "radius");
  json no_model = plan_body();
  no_model["model_id"] = 4242;
  EXPECT_TRUE(
      is_error(request(port(), http::verb::post, "/api/v1/plans", planner_, no_model.dump()), 422,
               "validation_failed"));
  json p0 = plan_body();
  p0["depth_per_turn_mm"] = 0;
  EXPECT_TRUE(is_error(request(port(), http::verb::post, "/api/v1/plans", planner_, p0.dump()), 422,
                       "invalid_parameter"));
  json outside = plan_body();
  outside["center_mm"] = {0, 0, 300};
  EXPECT_TRUE(is_error(request(port(), http::verb::post, "/api/v1/plans", planner_, outside.dump()),
                       422, "no_surface_near_center"));
}

TEST_F(PlanningTest, OuterOnlySkullIsAcceptedAsAModelButRefusedAPlanWithTheRange) {
  const std::string obj = read_file(CRANIO_SHARED_DATA "/meshes/skull-outer-lowres.obj");
  auto unitless = request(port(), http::verb::post, "/api/v1/models?name=skull.obj", planner_, obj,
                          "application/octet-stream");
  ASSERT_TRUE(is_error(unitless, 422, "unknown_unit"));
  auto m = request(port(), http::verb::post, "/api/v1/models?name=skull.obj&unit=cm", planner_, obj,
                   "application/octet-stream");
  ASSERT_EQ(m.status, 201) << m.body;
  const auto model = m.body_json();
  const double top_y = model["stats"]["bbox_max_mm"][1];
  json body = {{"model_id", model["id"]},
               {"center_mm", {0, top_y, 0}},
               {"axis", {0, 1, 0}},
               {"radius_mm", 10},
               {"depth_per_turn_mm", 0.5}};
  auto r = request(port(), http::verb::post, "/api/v1/plans", planner_, body.dump());
  ASSERT_TRUE(is_error(r, 422, "no_inner_surface")) << r.body;
  EXPECT_FALSE(r.body_json()["error"]["details"]["phi_ranges"].empty());
}

TEST_F(PlanningTest, ViewersCannotUploadOrPlan) {
  const std::string viewer = token_with_role("viewer");
  EXPECT_TRUE(
      is_error(request(port(), http::verb::post, "/api/v1/plans", viewer, plan_body().dump()), 403,
               "forbidden"));
  EXPECT_TRUE(
      is_error(request(port(), http::verb::post, "/api/v1/models", viewer, "x", "model/stl"), 403,
               "forbidden"));
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/models", viewer).status, 200);
}

TEST_F(PlanningTest, GarbageUploadsAre422WithTheSupportedFormats) {
  auto r =
      request(port(), http::verb::post, "/api/v1/models", planner_, "just some text", "text/plain");
  ASSERT_TRUE(is_error(r, 422, "unsupported_format"));
  EXPECT_TRUE(r.body_json()["error"]["details"].contains("supported"));
  EXPECT_TRUE(is_error(request(port(), http::verb::post, "/api/v1/models?name=x.stl", planner_,
                               "solid x\nbroken", "model/stl"),
                       422, "parse_failed"));
}

TEST(SeedPhantom, DemoServerStartsWithThePhantomModelOnce) {
  TempDir dir;
  std::string token;
  {
    Craniod server(dir.path() / "data", {"--seed-phantom", "--plugin-dir", CRANIO_PLUGIN_DIR});
    token = server.admin_token();
    auto list = request(server.port(), http::verb::get, "/api/v1/models", token).body_json();
    ASSERT_EQ(list["items"].size(), 1u);
    EXPECT_EQ(list["items"][0]["name"], "phantom-skull-seed1.stl");
    json body = {{"model_id", list["items"][0]["id"]},
                 {"center_mm", {0, 0, 70}},
                 {"use_outer_normal", true}};
    EXPECT_EQ(request(server.port(), http::verb::post, "/api/v1/plans", token, body.dump()).status,
              201);
  }
  Craniod again(dir.path() / "data", {"--seed-phantom"});
  EXPECT_EQ(
      request(again.port(), http::verb::get, "/api/v1/models", token).body_json()["items"].size(),
      1u);
}

}  // namespace
}  // namespace cranio::testing
