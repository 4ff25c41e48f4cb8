// One real craniod per test suite (starting one per test would only cost time), with a
// fresh data folder, the contract fixtures as plugins, and a small UI folder.
#pragma once

#include <gtest/gtest.h>

#include <fstream>
#include <memory>

#include "../unit/test_dir.h"
#include "craniod_process.h"
#include "http_client.h"

namespace cranio::testing {

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    make_web_root(dir_->path() / "web");
    server_ = std::make_unique<Craniod>(dir_->path() / "data", standard_args(dir_->path() / "web"));
    ASSERT_FALSE(server_->admin_token().empty()) << server_->stdout_text();
  }
  static void TearDownTestSuite() {
    server_.reset();
    dir_.reset();
  }

  static void make_web_root(const std::filesystem::path& web) {
    std::filesystem::create_directories(web / "assets");
    std::ofstream(web / "index.html") << "<!doctype html><title>Cranio</title>";
    std::ofstream(web / "assets" / "app.css") << "body{}";
    std::ofstream(web.parent_path() / "outside.txt") << "not for you";
    std::filesystem::create_symlink(web.parent_path() / "outside.txt", web / "link.txt");
  }

  static uint16_t port() { return server_->port(); }
  static const std::string& admin() { return server_->admin_token(); }

  // Creates a token with `role` through the API and returns its secret.
  static std::string token_with_role(const std::string& role) {
    auto r = request(port(), http::verb::post, "/api/v1/tokens", admin(),
                     json{{"name", role + "-user"}, {"role", role}}.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return r.body_json().value("token", "");
  }

  static inline std::unique_ptr<TempDir> dir_;
  static inline std::unique_ptr<Craniod> server_;
};

}  // namespace cranio::testing
