// POST /api/v1/registrations and /api/v1/hand-eye through the real craniod: a simulated
// camera view of the phantom registers to the seeded model and feeds a session; a cloud that
// does not fit is stored but refused by a session; bad input names its field. The real skull's
// outer surface, uploaded as a model, registers from a 15 mm / 15°-class guess.
#include <fstream>
#include <sstream>

#include "../unit/test_dir.h"
#include "craniod_process.h"
#include "geometry/mesh_io.h"
#include "http_client.h"
#include "phantom/phantom_skull.h"
#include "registration/simulated_view.h"
#include "registration/skull_views.h"

namespace cranio::testing {
namespace {

json rows(const Eigen::Isometry3d& T) {
  json r = json::array();
  for (int i = 0; i < 4; ++i) r.push_back({T(i, 0), T(i, 1), T(i, 2), T(i, 3)});
  return r;
}

std::string file_bytes(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(RegistrationApi, ACameraViewRegistersAndFeedsASessionAndBadInputIsNamed) {
  TempDir dir;
  auto args = standard_args(dir.path() / "web");
  args.push_back("--seed-phantom");
  Craniod server(dir.path() / "data", args);
  const std::string token = server.admin_token();
  auto post = [&](const std::string& path, const json& body) {
    return request(server.port(), http::verb::post, path, token, body.dump());
  };
  auto upload = [&](const std::string& bytes) {
    auto r = request(server.port(), http::verb::post, "/api/v1/blobs", token, bytes,
                     "application/octet-stream");
    EXPECT_EQ(r.status, 201) << r.body;
    return r.body_json()["hash"].get<std::string>();
  };
  auto plan = post("/api/v1/plans", json::parse(R"({"model_id":1,"center_mm":[0,0,71.3],
      "use_outer_normal":true,"radius_mm":4,"depth_per_turn_mm":1.0})"));
  ASSERT_EQ(plan.status, 201) << plan.body;

  // The simulated camera of the demo cell (cranio-camera's defaults): 600 mm from the vertex,
  // above the forehead, a cloud in metres. Seen from straight above, the egg is a dome whose
  // slides the probes find ambiguous (TRE ≈ 3 mm: unacceptable, rightly); from the front its
  // curvature pins the pose.
  const phantom::PhantomSkull skull{phantom::PhantomParams{}};
  const Eigen::Vector3d top = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
  const Eigen::Isometry3d T_camera_model =
      registration::look_at(top, Eigen::Vector3d(0, -1, 0.6), 600);
  const auto cloud = registration::simulate_depth_view(skull.mesh(), T_camera_model, {}, 5);
  registration::write_pcd(dir.path() / "view.pcd", cloud, registration::CloudUnit::kMetre);
  const std::string hash = upload(file_bytes(dir.path() / "view.pcd"));
  Eigen::Isometry3d T_base_model = Eigen::Isometry3d::Identity();
  T_base_model.translation() = Eigen::Vector3d(550, 0, 150);
  const Eigen::Isometry3d T_base_camera = T_base_model * T_camera_model.inverse();
  Eigen::Isometry3d guess = T_camera_model;
  guess.translation() += Eigen::Vector3d(5, -4, 6);
  auto reg = post("/api/v1/registrations", {{"model_id", 1},
                                            {"cloud_hash", hash},
                                            {"unit", "m"},
                                            {"T_base_camera", rows(T_base_camera)},
                                            {"initial_T_camera_model", rows(guess)},
                                            {"plan_id", plan.body_json()["id"]}});
  ASSERT_EQ(reg.status, 201) << reg.body;
  const json r = reg.body_json();
  {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) T(i, j) = r["T_camera_model"][i][j].get<double>();
    std::printf("phantom: error at the window %.2f mm, estimated TRE %.2f mm, observability %.5f\n",
                (T.inverse() * (T_camera_model * top) - top).norm(), r["tre_mm"].get<double>(),
                r["observability"].get<double>());
  }
  EXPECT_GT(r["fitness"].get<double>(), 0.9);
  EXPECT_TRUE(r["acceptable"].get<bool>()) << r["warnings"];
  EXPECT_NEAR(r["T_base_model"][0][3].get<double>(), 550, 2.0);
  EXPECT_NEAR(r["T_base_model"][2][3].get<double>(), 150, 2.0);
  EXPECT_EQ(request(server.port(), http::verb::get,
                    "/api/v1/registrations/" + std::to_string(r["id"].get<int>()), token)
                .body_json()["fitness"],
            r["fitness"]);
  auto session =
      post("/api/v1/sessions", {{"plan_id", plan.body_json()["id"]}, {"registration_id", r["id"]}});
  ASSERT_EQ(session.status, 201) << session.body;
  EXPECT_EQ(
      post("/api/v1/sessions/" + std::to_string(session.body_json()["id"].get<int>()) + "/abort",
           json::object())
          .status,
      200);

  // A face from the Kinect data is no skull: stored, flagged, and a session refuses it.
  const std::string face =
      upload(file_bytes(std::string(CRANIO_SHARED_DATA) + "/pointclouds/face_template_0.pcd"));
  auto bad = post("/api/v1/registrations", {{"model_id", 1},
                                            {"cloud_hash", face},
                                            {"unit", "m"},
                                            {"initial_T_camera_model", rows(guess)}});
  if (bad.status == 201) {
    EXPECT_FALSE(bad.body_json()["acceptable"].get<bool>()) << bad.body;
    auto refused = post("/api/v1/sessions", {{"plan_id", plan.body_json()["id"]},
                                             {"registration_id", bad.body_json()["id"]}});
    EXPECT_TRUE(is_error(refused, 422, "validation_failed")) << refused.body;
  } else {
    EXPECT_TRUE(is_error(bad, 422, "registration_failed")) << bad.body;
  }

  auto field = [](const HttpResult& h) {
    return h.body_json()["error"]["details"].value("field", "");
  };
  EXPECT_EQ(field(post("/api/v1/registrations", {{"model_id", 1}, {"cloud_hash", hash}})), "unit");
  EXPECT_EQ(
      field(post("/api/v1/registrations", {{"model_id", 1}, {"cloud_hash", hash}, {"unit", "cm"}})),
      "unit");
  EXPECT_EQ(field(post("/api/v1/registrations",
                       {{"model_id", 1}, {"cloud_hash", std::string(64, 'a')}, {"unit", "m"}})),
            "cloud_hash");
  EXPECT_EQ(field(post("/api/v1/registrations", {{"model_id", 1},
                                                 {"cloud_hash", hash},
                                                 {"unit", "m"},
                                                 {"options", {{"inlier_mm", -1}}}})),
            "options.inlier_mm");
  EXPECT_EQ(
      field(post("/api/v1/registrations",
                 {{"model_id", 1}, {"cloud_hash", hash}, {"unit", "m"}, {"T_base_camera", 3}})),
      "T_base_camera");
  // Found by review: options the robust stage ignored, radii that reach PCL unchecked, and
  // coordinates far enough to overflow the grids' indices.
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, json>>{{"fine_voxel_mm", -1},
                                                 {"icp_iterations", 0},
                                                 {"feature_radius_mm", 1e4},
                                                 {"normal_radius_mm", 0}})
    EXPECT_EQ(field(post("/api/v1/registrations", {{"model_id", 1},
                                                   {"cloud_hash", hash},
                                                   {"unit", "m"},
                                                   {"initial_T_camera_model", rows(guess)},
                                                   {"options", {{key, value}}}})),
              "options." + key);
  Eigen::Isometry3d far = guess;
  far.translation().x() = 1e12;
  EXPECT_EQ(field(post("/api/v1/registrations", {{"model_id", 1},
                                                 {"cloud_hash", hash},
                                                 {"unit", "m"},
                                                 {"initial_T_camera_model", rows(far)}})),
            "initial_T_camera_model");
  const json far_landmarks = json::array({{{"camera_mm", {1e300, 0, 0}}, {"model_mm", {0, 0, 0}}},
                                          {{"camera_mm", {0, 1, 0}}, {"model_mm", {0, 1, 0}}},
                                          {{"camera_mm", {0, 0, 1}}, {"model_mm", {0, 0, 1}}}});
  EXPECT_EQ(
      field(post(
          "/api/v1/registrations",
          {{"model_id", 1}, {"cloud_hash", hash}, {"unit", "m"}, {"landmarks", far_landmarks}})),
      "landmarks[0].camera_mm");
  const std::string junk = upload("not a point cloud at all");
  auto junk_r =
      post("/api/v1/registrations", {{"model_id", 1}, {"cloud_hash", junk}, {"unit", "m"}});
  EXPECT_TRUE(is_error(junk_r, 422, "bad_cloud")) << junk_r.body;

  // Hand-eye through the API (the solver itself is tested in the unit tests).
  auto he = post("/api/v1/hand-eye", {{"mode", "eye_in_hand"}, {"pairs", json::array()}});
  EXPECT_EQ(field(he), "pairs");
  auto he2 = post("/api/v1/hand-eye", {{"mode", "sideways"}, {"pairs", json::array()}});
  EXPECT_EQ(field(he2), "mode");
  EXPECT_EQ(request(server.port(), http::verb::get, "/api/v1/health").status, 200);
}

// The real outer surface (../shared/data/meshes, face included) uploaded as a model, seen by
// the 1280×960 camera from above the vertex, registered from a guess 12 mm / 12° off about the
// window: the robust fine stage (the default) and PCL's point-to-plane on the same cached
// model; a fine method that does not exist is named.
TEST(RegistrationApi, TheRealSkullRegistersFromAFarGuessOnTheCachedModel) {
  TempDir dir;
  auto args = standard_args(dir.path() / "web");
  for (size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == "--max-body-bytes") args[i + 1] = "67108864";  // the mesh is 9 MB of STL
  Craniod server(dir.path() / "data", args);
  const std::string token = server.admin_token();
  auto post = [&](const std::string& path, const json& body) {
    return request(server.port(), http::verb::post, path, token, body.dump());
  };
  const auto scene =
      registration::real_skull_scene(std::string(CRANIO_SHARED_DATA) + "/meshes/skull-outer.obj");
  auto model =
      request(server.port(), http::verb::post, "/api/v1/models?name=real-skull.stl&unit=mm", token,
              geometry::write_binary_stl(*scene.mesh), "application/octet-stream");
  ASSERT_TRUE(model.status == 201 || model.status == 200) << model.body.substr(0, 400);
  const int model_id = model.body_json()["id"];
  std::mt19937_64 rng(950017);  // a seed no tuning used
  const auto view = registration::draw_view(scene, registration::hd_depth_camera(), {}, rng);
  registration::write_pcd(dir.path() / "real.pcd", view.cloud_mm, registration::CloudUnit::kMetre);
  auto blob = request(server.port(), http::verb::post, "/api/v1/blobs", token,
                      file_bytes(dir.path() / "real.pcd"), "application/octet-stream");
  ASSERT_EQ(blob.status, 201) << blob.body;
  const Eigen::Isometry3d truth = view.T_camera_model.inverse();
  Eigen::Isometry3d guess =
      Eigen::Translation3d(view.window_mm + Eigen::Vector3d(7, -7, 7)) *
      Eigen::AngleAxisd(12 * M_PI / 180, Eigen::Vector3d(1, -1, 0.5).normalized()) *
      Eigen::Translation3d(-view.window_mm) * truth;
  ASSERT_GT(registration::error_at_mm(guess, truth, view.window_mm), 11.0);
  const json request_body = {{"model_id", model_id},
                             {"cloud_hash", blob.body_json()["hash"]},
                             {"unit", "m"},
                             {"initial_T_camera_model", rows(guess.inverse())}};
  auto error_of = [&](const json& r) {
    Eigen::Isometry3d T_camera_model = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) T_camera_model(i, j) = r["T_camera_model"][i][j].get<double>();
    return registration::error_at_mm(T_camera_model.inverse(), truth, view.window_mm);
  };
  auto robust = post("/api/v1/registrations", request_body);
  ASSERT_EQ(robust.status, 201) << robust.body;
  const json r = robust.body_json();
  EXPECT_EQ(r["fine_method"], "robust");
  EXPECT_LE(error_of(r), 0.5) << r.dump();
  EXPECT_TRUE(r["acceptable"].get<bool>()) << r["warnings"];
  EXPECT_GT(r["fine_stage"]["iterations"].get<int>(), 0);
  EXPECT_GT(r["tre_mm"].get<double>(), 0.0);

  json pcl = request_body;
  pcl["options"] = {{"fine_method", "point_to_plane"}};
  auto classic = post("/api/v1/registrations", pcl);
  ASSERT_EQ(classic.status, 201) << classic.body;
  EXPECT_EQ(classic.body_json()["fine_method"], "point_to_plane");
  std::printf(
      "real skull from %.1f mm: robust %.3f mm in %.0f ms, PCL point-to-plane %.3f mm in "
      "%.0f ms\n",
      registration::error_at_mm(guess, truth, view.window_mm), error_of(r),
      r["time_ms"]["total"].get<double>(), error_of(classic.body_json()),
      classic.body_json()["time_ms"]["total"].get<double>());

  // No guess and no landmarks: the global rotation search.
  json global = request_body;
  global.erase("initial_T_camera_model");
  auto found = post("/api/v1/registrations", global);
  ASSERT_EQ(found.status, 201) << found.body;
  EXPECT_EQ(found.body_json()["coarse_method"], "rotation_search");
  EXPECT_LE(error_of(found.body_json()), 0.5) << found.body;
  EXPECT_TRUE(found.body_json()["acceptable"].get<bool>()) << found.body_json()["warnings"];
  std::printf("real skull without a guess: %.3f mm in %.0f ms\n", error_of(found.body_json()),
              found.body_json()["time_ms"]["total"].get<double>());
  json bad_global = global;
  bad_global["options"] = {{"global_method", "guess"}};
  EXPECT_EQ(
      post("/api/v1/registrations", bad_global).body_json()["error"]["details"].value("field", ""),
      "options.global_method");

  json bad = request_body;
  bad["options"] = {{"fine_method", "nope"}};
  auto refused = post("/api/v1/registrations", bad);
  EXPECT_TRUE(is_error(refused, 422, "validation_failed")) << refused.body;
  EXPECT_EQ(refused.body_json()["error"]["details"].value("field", ""), "options.fine_method");
}

}  // namespace
}  // namespace cranio::testing
