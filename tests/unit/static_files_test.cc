#include "http/static_files.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_dir.h"

namespace cranio::server {
namespace {

class StaticFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(dir_.path() / "web" / "js");
    std::ofstream(dir_.path() / "web" / "index.html") << "<h1>ui</h1>";
    std::ofstream(dir_.path() / "web" / "js" / "app.js") << "console.log(1)";
    std::ofstream(dir_.path() / "secret.txt") << "do not serve";
    std::filesystem::create_symlink(dir_.path() / "secret.txt", dir_.path() / "web" / "leak.txt");
  }
  http::status status_of(const std::string& path, http::verb verb = http::verb::get) {
    StaticFiles files(dir_.path() / "web");
    Request req{verb, path, 11};
    try {
      return files.serve(req, path).result();
    } catch (const ApiError& e) {
      return e.status();
    }
  }
  testing::TempDir dir_;
};

TEST_F(StaticFilesTest, ServesFilesWithTheirMimeType) {
  StaticFiles files(dir_.path() / "web");
  Request req{http::verb::get, "/js/app.js", 11};
  auto res = files.serve(req, "/js/app.js");
  EXPECT_EQ(res.result(), http::status::ok);
  EXPECT_EQ(res[http::field::content_type], "text/javascript; charset=utf-8");
  EXPECT_EQ(res.body(), "console.log(1)");
  auto index = files.serve(req, "/");
  EXPECT_EQ(index[http::field::content_type], "text/html; charset=utf-8");
  EXPECT_EQ(index.body(), "<h1>ui</h1>");
}

TEST_F(StaticFilesTest, RefusesEveryWayOut) {
  EXPECT_EQ(status_of("/../secret.txt"), http::status::bad_request);
  EXPECT_EQ(status_of("/js/../../secret.txt"), http::status::bad_request);
  EXPECT_EQ(status_of("/./index.html"), http::status::bad_request);
  EXPECT_EQ(status_of("/..\\secret.txt"), http::status::bad_request);
  EXPECT_EQ(status_of("/leak.txt"), http::status::not_found);  // symlink out of the root
  EXPECT_EQ(status_of("/nothing.html"), http::status::not_found);
}

TEST_F(StaticFilesTest, OnlyGetAndHead) {
  EXPECT_EQ(status_of("/index.html", http::verb::head), http::status::ok);
  EXPECT_EQ(status_of("/index.html", http::verb::post), http::status::method_not_allowed);
}

TEST(MimeType, KnowsTheUiFileTypes) {
  EXPECT_EQ(StaticFiles::mime_type("a.CSS"), "text/css; charset=utf-8");
  EXPECT_EQ(StaticFiles::mime_type("a.svg"), "image/svg+xml");
  EXPECT_EQ(StaticFiles::mime_type("a.wasm"), "application/wasm");
  EXPECT_EQ(StaticFiles::mime_type("a.unknown"), "application/octet-stream");
}

}  // namespace
}  // namespace cranio::server
