// Hostile input against a craniod with its production limits (8 MiB JSON bodies): each
// case is a request that once crashed it, answered 500, or cost it memory or a thread.
#include <chrono>
#include <fstream>
#include <thread>

#include "../unit/zero_zip.h"
#include "cloud_reader.h"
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
    args.push_back("--seed-phantom");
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

// The high-water mark of craniod's resident memory, from /proc.
long peak_rss_mib(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6)) / 1024;
  return -1;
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
  const long rss = peak_rss_mib(server_->pid());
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

// The child that reads clouds is the real craniod binary; its limits are lowered here so
// that each way out of it happens.
TEST(CloudReaderChild, AReadThatNeedsMoreMemoryThanItsLimitIsRefusedByName) {
  std::ifstream in(CRANIO_SHARED_DATA "/pointclouds/person.pcd", std::ios::binary);
  const std::string cloud((std::istreambuf_iterator<char>(in)), {});
  server::CloudReaderLimits limits;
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
