// Hostile input against a craniod with its production limits (8 MiB JSON bodies): each
// case is a request that once crashed it, answered 500, or cost it memory or a thread.
#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <thread>

#include "../unit/zero_zip.h"
#include "cloud_reader.h"
#include "geometry/mesh_io.h"
#include "model_import_child.h"
#include "phantom/phantom_skull.h"
#include "server_fixture.h"

namespace cranio::testing {
namespace {

// The standard test server, but with the default body limits (256 MiB uploads, 8 MiB JSON):
// the deep document below is 400 KB, the zip bomb 2 MB.
class HostileInput : public ServerTest {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    make_web_root(dir_->path() / "web");
    auto args = standard_args(dir_->path() / "web");
    for (const char* a : {"--seed-phantom", "--import-timeout-s", "5"}) args.push_back(a);
    for (const char* flag : {"--max-json-body-bytes", "--max-body-bytes"}) {
      const auto it = std::find(args.begin(), args.end(), flag);
      args.erase(it, it + 2);
    }
    server_ = std::make_unique<Craniod>(dir_->path() / "data", args);
    ASSERT_FALSE(server_->admin_token().empty()) << server_->stdout_text();
  }
};

TEST_F(HostileInput, A200000DeepJsonBodyIs400NamingTheDepthLimitAndTheServerStaysUp) {
  // This body (400 KB, under the JSON size limit) segfaulted craniod: nlohmann parsed it, and
  // the first copy of the document recursed off the stack.
  const std::string token = token_with_role("operator");
  const std::string body = R"({"pairs":[{"T_base_flange":)" + std::string(200000, '[') +
                           std::string(200000, ']') + "}]}";
  auto r = request(port(), http::verb::post, "/api/v1/hand-eye", token, body);
  ASSERT_TRUE(is_error(r, 400, "invalid_json")) << r.body.substr(0, 300);
  EXPECT_EQ(r.body_json()["error"]["details"]["max_depth"], 64);
  EXPECT_EQ(r.body_json()["error"]["details"]["pointer"].get<std::string>().rfind(
                "/pairs/0/T_base_flange/0", 0),
            0u);
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

TEST_F(HostileInput, AnOutOfRangeNumberIs400NamingTheField) {
  // Was 500 "internal": nlohmann throws out_of_range, not parse_error, for 1e400.
  const std::string token = token_with_role("planner");
  auto r = request(port(), http::verb::post, "/api/v1/plans", token,
                   R"({"model_id":1,"center_mm":[0,0,1e400],"radius_mm":6})");
  ASSERT_TRUE(is_error(r, 400, "invalid_json")) << r.body;
  EXPECT_EQ(r.body_json()["error"]["details"]["pointer"], "/center_mm/2");
  EXPECT_NE(r.body_json()["error"]["message"].get<std::string>().find("center_mm/2"),
            std::string::npos);
}

TEST_F(HostileInput, AZipOfTwoGibOfZerosIsRefusedWithinThreeSecondsUnderOneGib) {
  // Was 422 after 9.4 s at 2.2 GB resident: the importer allocated what the zip declared.
  const std::string bomb = zero_zip(2048ull << 20);
  const std::string token = token_with_role("planner");
  const auto t0 = std::chrono::steady_clock::now();
  auto r = request(port(), http::verb::post, "/api/v1/models?name=series.zip", token, bomb,
                   "application/zip");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(is_error(r, 422, "too_large")) << r.body;
  EXPECT_LT(s, 3.0);
  const long rss = proc_status_mib(server_->pid(), "VmHWM");  // the high-water mark
  ASSERT_GT(rss, 0);
  EXPECT_LT(rss, 1024);
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

TEST_F(HostileInput, ACloudThatCrashedPclsReaderIs422AndCraniodLives) {
  // Found by fuzz_point_cloud: PCL 1.13's PCDReader dereferenced null on this header. The
  // header is now checked first, and the reader runs in a child process anyway.
  std::ifstream in(CRANIO_FUZZ_REGRESSIONS "/fuzz_point_cloud/pcd-reader-segv", std::ios::binary);
  const std::string cloud((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(cloud.size(), 100u);
  const std::string op = token_with_role("operator");
  auto blob =
      request(port(), http::verb::post, "/api/v1/blobs", op, cloud, "application/octet-stream");
  ASSERT_EQ(blob.status, 201) << blob.body;
  auto r = request(
      port(), http::verb::post, "/api/v1/registrations", op,
      json{{"model_id", 1}, {"cloud_hash", blob.body_json()["hash"]}, {"unit", "m"}}.dump());
  ASSERT_TRUE(is_error(r, 422, "bad_cloud")) << r.body;
  EXPECT_NE(r.body.find("PCD header is malformed"), std::string::npos) << r.body;
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

// A JSON value changed into something a buggy script might send instead.
json mutate(const json& value, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> pick(0, 11);
  switch (pick(rng)) {
    case 0:
      return nullptr;
    case 1:
      return true;
    case 2:
      return -1;
    case 3:
      return 1e308;
    case 4:
      return "";
    case 5:
      return json::array();
    case 6:
      return json::object();
    case 7:
      return std::string(10000, 'z');
    case 8:
      return json::array({value, value});
    case 9:
      return -9223372036854775807LL;
    case 10:
      return 3.5;
    default: {
      json deep = 0;
      for (int i = 0; i < 60; ++i) deep = json::array({deep});
      return deep;
    }
  }
}

// Every leaf or member replaced, removed, or joined by an unknown key, one change at a time.
json mutated_body(json body, std::mt19937_64& rng) {
  std::vector<json::json_pointer> places;
  std::function<void(const json&, const json::json_pointer&)> walk =
      [&](const json& j, const json::json_pointer& at) {
        places.push_back(at);
        if (j.is_object())
          for (const auto& [k, v] : j.items()) walk(v, at / k);
        if (j.is_array())
          for (size_t i = 0; i < j.size(); ++i) walk(j[i], at / i);
      };
  walk(body, json::json_pointer());
  const auto& at = places[std::uniform_int_distribution<size_t>(0, places.size() - 1)(rng)];
  const int how = std::uniform_int_distribution<int>(0, 3)(rng);
  if (how == 0 && !at.empty() && body[at.parent_pointer()].is_object())
    body[at.parent_pointer()].erase(at.back());
  else if (how == 1 && body[at].is_object())
    body[at]["unknown_key"] = mutate(nullptr, rng);
  else if (at.empty())
    body = mutate(body, rng);
  else
    body[at] = mutate(body[at], rng);
  return body;
}

TEST_F(HostileInput, MutatedBodiesOnEveryJsonRouteNeverAnswer500) {
  // Each route's own validation, through the real router and handlers: whatever a script
  // sends instead of the documented body is a 4xx naming what is wrong, never a 500.
  const std::string op = token_with_role("operator");
  const std::string admin_token = admin();
  const std::string identity = "[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]";
  struct Route {
    std::string target, token;
    json body;
  };
  const std::vector<Route> routes = {
      {"/api/v1/tokens", admin_token, {{"name", "n"}, {"role", "viewer"}}},
      {"/api/v1/plans", op,
       json::parse(R"({"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,)"
                   R"("radius_mm":4,"depth_per_turn_mm":0.5})")},
      {"/api/v1/hand-eye",
       op,
       {{"pairs", json::array({{{"T_base_flange", json::parse(identity)},
                                {"T_camera_marker", json::parse(identity)}}})},
        {"method", "park"}}},
      {"/api/v1/registrations",
       op,
       {{"model_id", 1},
        {"cloud_hash", std::string(64, 'a')},
        {"unit", "mm"},
        {"options", {{"icp_iterations", 5}}}}},
      {"/api/v1/sessions",
       op,
       {{"plan_id", 1},
        {"realtime", false},
        {"hardware", "sim"},
        {"hardware_config", {{"skull_shift_mm", {0, 0, 0}}}}}},
  };
  std::mt19937_64 rng(16);
  std::map<int, int> statuses;
  for (const auto& route : routes) {
    // A session that passes validation arms a simulated cell (~1.5 s): fewer of those.
    const int tries = route.target == "/api/v1/sessions" ? 8 : 60;
    for (int i = 0; i < tries; ++i) {
      const json body = mutated_body(route.body, rng);
      auto r = request(port(), http::verb::post, route.target, route.token, body.dump());
      ++statuses[r.status];
      ASSERT_GT(r.status, 0) << route.target << " dropped the connection for " << body.dump();
      ASSERT_LT(r.status, 500) << route.target << " " << r.body << "\nfor "
                               << body.dump().substr(0, 400);
      if (r.status == 201 && route.target == "/api/v1/sessions") {
        const std::string id = std::to_string(r.body_json()["id"].get<int64_t>());
        request(port(), http::verb::post, "/api/v1/sessions/" + id + "/abort", op);
      }
    }
  }
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
  EXPECT_GT(statuses[400] + statuses[422], 80) << "the mutations were not refused";
}

// The child that reads clouds is the real craniod binary; its limits are lowered here so
// that each way out of it happens.
TEST(ChildParsers, AnImportThatOutlivesItsTimeIsKilledAndRefusedByName) {
  const std::string stl = geometry::write_binary_stl(phantom::PhantomSkull({}).mesh());
  server::ChildLimits limits;
  limits.executable = CRANIOD_PATH;
  const auto ok =
      server::import_model_in_child(stl, "p.stl", "", geometry::ImportOptions{}, limits);
  EXPECT_GT(ok.mesh.triangle_count(), 1000u);
  EXPECT_EQ(ok.kind, "mesh");
  try {
    server::import_model_in_child("solid x\nendsolid x\n", "x.stl", "", {}, limits);
    FAIL();
  } catch (const geometry::ImportError& e) {
    EXPECT_EQ(e.code(), "parse_failed") << e.what();  // the child's own refusal, passed on
  }
  limits.timeout_s = 0.001;
  try {
    server::import_model_in_child(stl, "p.stl", "", geometry::ImportOptions{}, limits);
    FAIL();
  } catch (const geometry::ImportError& e) {
    EXPECT_EQ(e.code(), "import_failed");
    EXPECT_NE(std::string(e.what()).find("took longer"), std::string::npos) << e.what();
  }
}

TEST(ChildParsers, ACloudReadThatNeedsMoreMemoryThanItsLimitIsRefusedByName) {
  std::ifstream in(CRANIO_SHARED_DATA "/pointclouds/person.pcd", std::ios::binary);
  const std::string cloud((std::istreambuf_iterator<char>(in)), {});
  server::ChildLimits limits;
  limits.executable = CRANIOD_PATH;
  const auto ok = server::read_cloud_in_child(cloud, registration::CloudUnit::kMetre,
                                              std::filesystem::temp_directory_path(), limits);
  EXPECT_GT(ok.size(), 10000u);
  limits.max_address_space_bytes = 48ull << 20;  // less than craniod's own libraries map
  try {
    server::read_cloud_in_child(cloud, registration::CloudUnit::kMetre,
                                std::filesystem::temp_directory_path(), limits);
    FAIL();
  } catch (const registration::RegistrationError& e) {
    EXPECT_EQ(e.code(), "bad_cloud") << e.what();
  }
  limits.max_address_space_bytes = 4ull << 30;
  limits.timeout_s = 0.001;
  try {
    server::read_cloud_in_child(cloud, registration::CloudUnit::kMetre,
                                std::filesystem::temp_directory_path(), limits);
    FAIL();
  } catch (const registration::RegistrationError& e) {
    EXPECT_NE(std::string(e.what()).find("took longer"), std::string::npos) << e.what();
  }
}

TEST_F(HostileInput, APlyThatHungAssimpIs422AndTheWorkerIsFree) {
  // Found by fuzz_model_import: 183 bytes on which assimp's PLY reader never returns (a
  // worker lost for good). The header is checked first now; the import runs in a child
  // craniod anyway, killed at --import-timeout-s (5 s here).
  std::ifstream in(CRANIO_FUZZ_REGRESSIONS "/fuzz_model_import/ply-assimp-hang", std::ios::binary);
  std::string ply((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(ply.size(), 100u);
  ply.erase(0, 1);  // the harness's first byte picks the file name
  const std::string token = token_with_role("planner");
  const auto t0 = std::chrono::steady_clock::now();
  auto r = request(port(), http::verb::post, "/api/v1/models?name=hang.ply", token, ply,
                   "application/octet-stream");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_LT(s, 8.0);
  // The worker is free again: an ordinary upload is imported.
  const std::string stl = geometry::write_binary_stl(phantom::PhantomSkull({}).mesh());
  const int status = request(port(), http::verb::post, "/api/v1/models?name=ok.stl", token, stl,
                             "application/octet-stream")
                         .status;
  EXPECT_TRUE(status == 200 || status == 201) << status;
}

// Every input fuzzing found (fuzz/regressions: refused by a check of ours; fuzz/contained:
// failing inside a library with only the child process between it and craniod) goes
// through the real API: 422 for models, < 500 for clouds, and craniod lives.
std::vector<std::filesystem::path> fuzz_findings(const std::string& target) {
  std::vector<std::filesystem::path> out;
  for (const char* root : {CRANIO_FUZZ_REGRESSIONS, CRANIO_FUZZ_CONTAINED}) {
    const std::filesystem::path dir = std::filesystem::path(root) / target;
    if (std::filesystem::is_directory(dir))
      for (const auto& f : std::filesystem::directory_iterator(dir)) out.push_back(f.path());
  }
  return out;
}

TEST_F(HostileInput, EveryFuzzFindingIsRefusedThroughTheApiAndCraniodLives) {
  static const char* kNames[] = {"m.stl", "m.obj",    "m.ply", "v.mha",
                                 "v.nii", "v.nii.gz", "s.zip", ""};
  const std::string planner = token_with_role("planner");
  const std::string op = token_with_role("operator");
  int models = 0, clouds = 0;
  for (const auto& f : fuzz_findings("fuzz_model_import")) {
    std::ifstream in(f, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const std::string name = kNames[static_cast<unsigned char>(bytes[0]) % 8];
    bytes.erase(0, 1);
    auto r = request(port(), http::verb::post, "/api/v1/models?name=" + name, planner, bytes,
                     "application/octet-stream");
    EXPECT_EQ(r.status, 422) << f << ": " << r.body;
    ++models;
  }
  for (const auto& f : fuzz_findings("fuzz_point_cloud")) {
    std::ifstream in(f, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    auto blob =
        request(port(), http::verb::post, "/api/v1/blobs", op, bytes, "application/octet-stream");
    ASSERT_TRUE(blob.status == 200 || blob.status == 201) << blob.body;
    auto r = request(
        port(), http::verb::post, "/api/v1/registrations", op,
        json{{"model_id", 1}, {"cloud_hash", blob.body_json()["hash"]}, {"unit", "m"}}.dump());
    EXPECT_LT(r.status, 500) << f << ": " << r.body;
    ++clouds;
  }
  EXPECT_GE(models, 2);
  EXPECT_GE(clouds, 5);
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

TEST_F(HostileInput, AViewerOnTheEventStreamHearsOfChangesButNotTheAuditTrail) {
  // GET /audit is admin-only; the event stream used to send viewers every entry in full.
  auto viewer = request(port(), http::verb::post, "/api/v1/tokens", admin(),
                        R"({"name":"watcher","role":"viewer"})");
  ASSERT_EQ(viewer.status, 201);
  WsClient as_viewer(port(), "/api/v1/events", viewer.body_json()["token"]);
  WsClient as_admin(port(), "/api/v1/events", admin());
  EXPECT_EQ(as_viewer.read()["audit"], false);
  EXPECT_EQ(as_admin.read()["audit"], true);
  ASSERT_EQ(request(port(), http::verb::post, "/api/v1/tokens", admin(),
                    R"({"name":"secret-name","role":"planner"})")
                .status,
            201);
  const json seen = as_viewer.read();
  EXPECT_EQ(seen["type"], "change");
  EXPECT_EQ(seen["action"], "token.create");
  EXPECT_EQ(seen.dump().find("secret-name"), std::string::npos) << seen.dump();
  EXPECT_FALSE(seen.contains("actor"));
  const json full = as_admin.read();
  EXPECT_EQ(full["type"], "audit");
  EXPECT_EQ(full["entry"]["details"]["name"], "secret-name");
}

TEST_F(HostileInput, RevokingATokenClosesTheWebSocketsItOpened) {
  auto viewer = request(port(), http::verb::post, "/api/v1/tokens", admin(),
                        R"({"name":"soon-revoked","role":"viewer"})");
  ASSERT_EQ(viewer.status, 201);
  WsClient ws(port(), "/api/v1/events", viewer.body_json()["token"]);
  ASSERT_EQ(ws.read()["type"], "hello");
  const std::string id = std::to_string(viewer.body_json()["id"].get<int64_t>());
  ASSERT_EQ(request(port(), http::verb::delete_, "/api/v1/tokens/" + id, admin()).status, 200);
  // Closed by the server (a system_error), not left open until the read times out.
  EXPECT_THROW(
      {
        for (int i = 0; i < 10; ++i) ws.read(5.0);
      },
      boost::system::system_error);
}

TEST_F(HostileInput, AMalformedTargetIsLoggedWithoutItsQuery) {
  const std::string reply = raw_exchange(
      port(),
      "GET /api/v1/x%zz?access_token=cranio_leakedsecret HTTP/1.1\r\nHost: x\r\nConnection: "
      "close\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << reply;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the log is written by a worker
  EXPECT_NE(server_->stderr_text().find("/api/v1/x%zz"), std::string::npos);
  EXPECT_EQ(server_->stderr_text().find("leakedsecret"), std::string::npos);
}

}  // namespace
}  // namespace cranio::testing
