// System, health, plugins, static files and blobs over real HTTP.
#include <set>

#include "server_fixture.h"

namespace cranio::testing {
namespace {

using ApiTest = ServerTest;

TEST_F(ApiTest, SystemIsPublicAndDescribesTheServer) {
  auto r = request(port(), http::verb::get, "/api/v1/system");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("content-type"), "application/json");
  auto j = r.body_json();
  EXPECT_EQ(j["name"], "craniod");
  EXPECT_TRUE(j["api_version"].is_number_integer());
  EXPECT_EQ(j["api_version"], 1);
  EXPECT_TRUE(j["version"].is_string());
  EXPECT_GE(j["uptime_s"].get<double>(), 0.0);
  EXPECT_EQ(j["plugins"]["planner"], 2);  // fixture-good and spiral
  EXPECT_GE(j["plugins"]["refused"].get<int>(), 9);
}

TEST_F(ApiTest, HealthReportsItsChecks) {
  auto r = request(port(), http::verb::get, "/api/v1/health");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body_json()["status"], "ok");
  EXPECT_EQ(r.body_json()["checks"]["database"], "ok");
}

TEST_F(ApiTest, PluginsListsLoadedAndRefusedWithReasons) {
  auto r = request(port(), http::verb::get, "/api/v1/plugins", admin());
  ASSERT_EQ(r.status, 200) << r.body;
  auto j = r.body_json();
  std::set<std::string> loaded;
  for (const auto& p : j["loaded"]) loaded.insert(p["name"]);
  EXPECT_EQ(loaded, (std::set<std::string>{"fixture-good", "spiral", "sim", "fri", "cma",
                                           "force-threshold", "projection", "stop", "open_loop"}));
  std::map<std::string, std::string> codes;
  for (const auto& p : j["refused"])
    codes[std::filesystem::path(p["path"].get<std::string>()).filename().string()] = p["code"];
  EXPECT_EQ(codes["wrong_major.so"], "abi_major_mismatch");
  EXPECT_EQ(codes["newer_minor.so"], "abi_minor_newer");
  EXPECT_EQ(codes["no_entry.so"], "missing_entry_symbol");
  EXPECT_EQ(codes["null_descriptor.so"], "null_descriptor");
  EXPECT_EQ(codes["short_descriptor.so"], "short_descriptor");
  EXPECT_EQ(codes["unknown_kind.so"], "unknown_kind");
  EXPECT_EQ(codes["init_fails.so"], "init_failed");
  EXPECT_EQ(codes["zz_duplicate_name.so"], "duplicate_name");
  // The refusals were logged as structured lines too.
  EXPECT_NE(server_->stderr_text().find("\"event\":\"plugin.refused\""), std::string::npos);
}

TEST_F(ApiTest, PluginsCanBeFilteredByKindAndABadKindIsAnError) {
  auto r = request(port(), http::verb::get, "/api/v1/plugins?kind=perception", admin());
  ASSERT_EQ(r.status, 200);
  const auto body = r.body_json();
  std::set<std::string> names;
  for (const auto& p : body["loaded"]) names.insert(p["name"].get<std::string>());
  EXPECT_EQ(names, (std::set<std::string>{"cma", "force-threshold"}));
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/api/v1/plugins?kind=robot", admin()), 400,
                       "bad_parameter"));
}

TEST_F(ApiTest, ServesTheUiWithMimeTypes) {
  auto index = request(port(), http::verb::get, "/");
  ASSERT_EQ(index.status, 200);
  EXPECT_EQ(index.header("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(index.body.find("Cranio"), std::string::npos);
  auto css = request(port(), http::verb::get, "/assets/app.css");
  EXPECT_EQ(css.header("content-type"), "text/css; charset=utf-8");
  auto head = request(port(), http::verb::head, "/index.html");
  EXPECT_EQ(head.status, 200);
  EXPECT_EQ(head.header("content-length"), std::to_string(index.body.size()));
}

TEST_F(ApiTest, TraversalAttemptsGetTheEnvelope) {
  // Raw requests, because a client library would normalise the dots away.
  for (const std::string target : {"/../outside.txt", "/assets/../../outside.txt",
                                   "/%2e%2e/outside.txt", "/assets/%2E%2E/%2E%2E/outside.txt"}) {
    const std::string reply =
        raw_exchange(port(), "GET " + target + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << target << " -> " << reply;
    EXPECT_NE(reply.find("\"code\":\"bad_path\""), std::string::npos) << reply;
    EXPECT_EQ(reply.find("not for you"), std::string::npos);
  }
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/link.txt"), 404, "not_found"));
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/a%00b"), 400, "bad_target"));
}

TEST_F(ApiTest, UnknownRoutesAndMethodsGetTheEnvelope) {
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/api/v1/nothing-here"), 404, "not_found"));
  auto r = request(port(), http::verb::put, "/api/v1/system");
  EXPECT_TRUE(is_error(r, 405, "method_not_allowed"));
  EXPECT_EQ(r.header("allow"), "GET");
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/nothing.html"), 404, "not_found"));
}

TEST_F(ApiTest, BlobsRoundTripByContentHash) {
  const std::string token = token_with_role("planner");
  const std::string bytes = std::string("solid\0binary\xff", 13);
  auto put = request(port(), http::verb::post, "/api/v1/blobs", token, bytes, "model/stl");
  ASSERT_EQ(put.status, 201) << put.body;
  const std::string hash = put.body_json()["hash"];
  EXPECT_EQ(hash.size(), 64u);
  auto again = request(port(), http::verb::post, "/api/v1/blobs", token, bytes, "model/stl");
  EXPECT_EQ(again.status, 200);  // same content, stored once
  auto get = request(port(), http::verb::get, "/api/v1/blobs/" + hash, token);
  ASSERT_EQ(get.status, 200);
  EXPECT_EQ(get.body, bytes);
  EXPECT_EQ(get.header("content-type"), "model/stl");
  // The raw bytes may be a DICOM series with its patient's identity: not for a viewer.
  EXPECT_TRUE(
      is_error(request(port(), http::verb::get, "/api/v1/blobs/" + hash, token_with_role("viewer")),
               403, "forbidden"));
  EXPECT_TRUE(
      is_error(request(port(), http::verb::get, "/api/v1/blobs/xyz", token), 400, "bad_parameter"));
  EXPECT_TRUE(
      is_error(request(port(), http::verb::get, "/api/v1/blobs/" + std::string(64, 'a'), token),
               404, "not_found"));
  EXPECT_TRUE(is_error(request(port(), http::verb::post, "/api/v1/blobs", token, "", "model/stl"),
                       422, "empty_body"));
}

}  // namespace
}  // namespace cranio::testing
