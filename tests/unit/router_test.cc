#include "http/router.h"

#include <gtest/gtest.h>

namespace cranio::server {
namespace {

Response ok(RequestContext& ctx) {
  return ctx.reply(http::status::ok, json::object());
}

class RouterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    router_.add(http::verb::get, "/api/v1/tokens", auth::Role::kAdmin, ok);
    router_.add(http::verb::post, "/api/v1/tokens", auth::Role::kAdmin, ok);
    router_.add(http::verb::delete_, "/api/v1/tokens/{id}", auth::Role::kAdmin, ok);
    router_.add(http::verb::get, "/api/v1/system", std::nullopt, ok);
  }
  static http::status status_of(const std::function<void()>& f) {
    try {
      f();
    } catch (const ApiError& e) {
      return e.status();
    }
    return http::status::ok;
  }
  Router router_;
};

TEST_F(RouterTest, MatchesLiteralAndParameterSegments) {
  auto m = router_.match(http::verb::delete_, "/api/v1/tokens/42");
  EXPECT_EQ(m.route->pattern, "/api/v1/tokens/{id}");
  EXPECT_EQ(m.params.at("id"), "42");
  EXPECT_EQ(router_.match(http::verb::get, "/api/v1/system").route->pattern, "/api/v1/system");
}

TEST_F(RouterTest, ToleratesATrailingSlash) {
  EXPECT_EQ(router_.match(http::verb::get, "/api/v1/system/").route->pattern, "/api/v1/system");
}

TEST_F(RouterTest, UnknownPathIs404) {
  EXPECT_EQ(status_of([&] { router_.match(http::verb::get, "/api/v1/nothing"); }),
            http::status::not_found);
  EXPECT_EQ(status_of([&] { router_.match(http::verb::get, "/api/v1/tokens/1/x"); }),
            http::status::not_found);
}

TEST_F(RouterTest, WrongMethodIs405ListingTheAllowedOnes) {
  try {
    router_.match(http::verb::put, "/api/v1/tokens");
    FAIL() << "expected 405";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), http::status::method_not_allowed);
    EXPECT_EQ(e.details()["allow"], "GET, POST");
  }
}

TEST_F(RouterTest, HeadIsServedByGetRoutes) {
  EXPECT_EQ(router_.match(http::verb::head, "/api/v1/system").route->verb, http::verb::get);
}

TEST(RequestContext, RejectsNonIntegerIds) {
  Request req{http::verb::get, "/x", 11};
  RequestContext ctx(req, "/x", {}, 1024);
  ctx.set_params({{"id", "12abc"}});
  EXPECT_THROW(ctx.param_id("id"), ApiError);
  ctx.set_params({{"id", "-3"}});
  EXPECT_THROW(ctx.param_id("id"), ApiError);
  ctx.set_params({{"id", "7"}});
  EXPECT_EQ(ctx.param_id("id"), 7);
}

TEST(RequestContext, JsonBodyChecksTypeSizeSyntaxAndShape) {
  auto status = [](const std::string& type, const std::string& body, uint32_t limit) {
    Request req{http::verb::post, "/x", 11};
    if (!type.empty()) req.set(http::field::content_type, type);
    req.body() = body;
    RequestContext ctx(req, "/x", {}, limit);
    try {
      ctx.json_body();
    } catch (const ApiError& e) {
      return e.status();
    }
    return http::status::ok;
  };
  EXPECT_EQ(status("application/json", R"({"a":1})", 1024), http::status::ok);
  EXPECT_EQ(status("Application/JSON; charset=utf-8", R"({"a":1})", 1024), http::status::ok);
  EXPECT_EQ(status("text/plain", R"({"a":1})", 1024), http::status::unsupported_media_type);
  EXPECT_EQ(status("", R"({"a":1})", 1024), http::status::unsupported_media_type);
  EXPECT_EQ(status("application/json", std::string(2000, ' '), 1024),
            http::status::payload_too_large);
  EXPECT_EQ(status("application/json", R"({"a":)", 1024), http::status::bad_request);
  EXPECT_EQ(status("application/json", "[1,2]", 1024), http::status::bad_request);
}

}  // namespace
}  // namespace cranio::server
