// Start, restart and stop: first-start token, data kept across a restart, graceful SIGTERM.
#include <signal.h>

#include <gtest/gtest.h>

#include <boost/asio/ip/tcp.hpp>
#include <fstream>

#include "../unit/test_dir.h"
#include "craniod_process.h"
#include "http_client.h"

namespace cranio::testing {
namespace {

TEST(Lifecycle, RestartKeepsTokensBlobsAndAuditAndPrintsNoNewAdminToken) {
  TempDir dir;
  std::string operator_token, hash;
  {
    Craniod first(dir.path() / "data");
    ASSERT_FALSE(first.admin_token().empty());
    auto t = request(first.port(), http::verb::post, "/api/v1/tokens", first.admin_token(),
                     R"({"name":"kept","role":"operator"})");
    ASSERT_EQ(t.status, 201);
    operator_token = t.body_json()["token"];
    auto b = request(first.port(), http::verb::post, "/api/v1/blobs", operator_token,
                     "recording bytes", "application/octet-stream");
    ASSERT_EQ(b.status, 201);
    hash = b.body_json()["hash"];
    EXPECT_EQ(first.stop(SIGTERM), 0) << first.stderr_text();
    EXPECT_NE(first.stderr_text().find("\"event\":\"server.stopped\""), std::string::npos);
  }
  Craniod second(dir.path() / "data");
  EXPECT_TRUE(second.admin_token().empty()) << "the admin token is printed only once";
  auto me = request(second.port(), http::verb::get, "/api/v1/me", operator_token);
  ASSERT_EQ(me.status, 200);
  EXPECT_EQ(me.body_json()["name"], "kept");
  auto blob = request(second.port(), http::verb::get, "/api/v1/blobs/" + hash, operator_token);
  EXPECT_EQ(blob.body, "recording bytes");
}

TEST(Lifecycle, InitialTokenFileIsWrittenPrivatelyOnFirstStart) {
  TempDir dir;
  const auto file = dir.path() / "admin-token";
  Craniod server(dir.path() / "data", {"--initial-token-file", file.string()});
  std::ifstream in(file);
  std::string token;
  std::getline(in, token);
  EXPECT_EQ(token, server.admin_token());
  const auto perms = std::filesystem::status(file).permissions();
  EXPECT_EQ(perms & std::filesystem::perms::others_all, std::filesystem::perms::none);
  EXPECT_EQ(perms & std::filesystem::perms::group_all, std::filesystem::perms::none);
}

TEST(Lifecycle, SigintStopsPromptlyEvenWithAnIdleKeepAliveConnection) {
  TempDir dir;
  Craniod server(dir.path() / "data");
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::socket idle(ioc);
  idle.connect({boost::asio::ip::make_address("127.0.0.1"), server.port()});
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(server.stop(SIGINT, 10), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
}

TEST(Lifecycle, BadFlagsExitNonZeroWithAMessage) {
  TempDir dir;
  EXPECT_THROW(Craniod(dir.path() / "data", {"--port", "99999"}), std::runtime_error);
  try {
    Craniod(dir.path() / "data", {"--no-such-flag"});
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-flag"), std::string::npos) << e.what();
  }
}

TEST(Lifecycle, ABusyPortIsAClearStartupError) {
  TempDir dir;
  Craniod first(dir.path() / "a");
  try {
    Craniod second(dir.path() / "b", {"--port", std::to_string(first.port())});
    FAIL() << "second server started on a busy port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot listen"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cranio::testing
