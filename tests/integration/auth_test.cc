// Tokens and roles: 401 without or with a bad token, 403 with too low a role, audit trail.
#include "server_fixture.h"

namespace cranio::testing {
namespace {

using AuthTest = ServerTest;

TEST_F(AuthTest, MissingOrInvalidTokenIs401) {
  auto r = request(port(), http::verb::get, "/api/v1/plugins");
  EXPECT_TRUE(is_error(r, 401, "unauthorized"));
  EXPECT_EQ(r.header("www-authenticate"), "Bearer");
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/api/v1/plugins", "cranio_deadbeef"), 401,
                       "unauthorized"));
  EXPECT_TRUE(is_error(request(port(), http::verb::get, "/api/v1/plugins", "garbage"), 401,
                       "unauthorized"));
}

TEST_F(AuthTest, TooLowARoleIs403AndIsAudited) {
  const std::string viewer = token_with_role("viewer");
  auto r = request(port(), http::verb::post, "/api/v1/tokens", viewer,
                   R"({"name":"sneaky","role":"admin"})");
  ASSERT_TRUE(is_error(r, 403, "forbidden"));
  EXPECT_EQ(r.body_json()["error"]["details"]["required_role"], "admin");
  EXPECT_EQ(r.body_json()["error"]["details"]["role"], "viewer");
  const std::string planner = token_with_role("planner");
  EXPECT_TRUE(
      is_error(request(port(), http::verb::post, "/api/v1/blobs", viewer, "x", "text/plain"), 403,
               "forbidden"));
  EXPECT_EQ(request(port(), http::verb::post, "/api/v1/blobs", planner, "x", "text/plain").status,
            201);
  auto audit = request(port(), http::verb::get, "/api/v1/audit?limit=50", admin()).body_json();
  bool denied = false;
  for (const auto& e : audit["items"])
    if (e["action"] == "access.denied" && e["actor"] == "viewer-user") denied = true;
  EXPECT_TRUE(denied) << audit.dump();
}

TEST_F(AuthTest, ViewerCanReadButNotWrite) {
  const std::string viewer = token_with_role("viewer");
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/plugins", viewer).status, 200);
  auto me = request(port(), http::verb::get, "/api/v1/me", viewer);
  EXPECT_EQ(me.body_json()["role"], "viewer");
  EXPECT_TRUE(
      is_error(request(port(), http::verb::get, "/api/v1/tokens", viewer), 403, "forbidden"));
}

TEST_F(AuthTest, AdminCreatesListsAndRevokesTokens) {
  auto created = request(port(), http::verb::post, "/api/v1/tokens", admin(),
                         R"({"name":"night shift","role":"operator"})");
  ASSERT_EQ(created.status, 201) << created.body;
  const auto c = created.body_json();
  EXPECT_EQ(c["role"], "operator");
  const std::string secret = c["token"];
  const int64_t id = c["id"];
  auto list = request(port(), http::verb::get, "/api/v1/tokens", admin());
  EXPECT_EQ(list.body.find(secret), std::string::npos) << "secrets are never listed";
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/me", secret).status, 200);
  auto revoked =
      request(port(), http::verb::delete_, "/api/v1/tokens/" + std::to_string(id), admin());
  ASSERT_EQ(revoked.status, 200) << revoked.body;
  EXPECT_TRUE(revoked.body_json()["revoked_at"].is_string());
  EXPECT_TRUE(
      is_error(request(port(), http::verb::get, "/api/v1/me", secret), 401, "unauthorized"));
  EXPECT_TRUE(is_error(
      request(port(), http::verb::delete_, "/api/v1/tokens/" + std::to_string(id), admin()), 409,
      "already_revoked"));
  EXPECT_TRUE(is_error(request(port(), http::verb::delete_, "/api/v1/tokens/99999", admin()), 404,
                       "not_found"));
  EXPECT_TRUE(is_error(request(port(), http::verb::delete_, "/api/v1/tokens/abc", admin()), 400,
                       "bad_parameter"));
}

TEST_F(AuthTest, TheLastAdminCannotBeRevoked) {
  auto me = request(port(), http::verb::get, "/api/v1/me", admin()).body_json();
  EXPECT_TRUE(
      is_error(request(port(), http::verb::delete_,
                       "/api/v1/tokens/" + std::to_string(me["id"].get<int64_t>()), admin()),
               409, "last_admin"));
}

TEST_F(AuthTest, TokenRequestsAreValidatedFieldByField) {
  auto bad = [&](const std::string& body, const std::string& field) {
    auto r = request(port(), http::verb::post, "/api/v1/tokens", admin(), body);
    EXPECT_TRUE(is_error(r, 422, "validation_failed")) << body;
    EXPECT_EQ(r.body_json()["error"]["details"]["field"], field) << body;
  };
  bad(R"({"role":"viewer"})", "name");
  bad(R"({"name":"","role":"viewer"})", "name");
  bad(R"({"name":"x"})", "role");
  bad(R"({"name":"x","role":"root"})", "role");
  bad(R"({"name":"x","role":"viewer","expires":1})", "expires");
}

TEST_F(AuthTest, MalformedJsonAndWrongContentTypeGetTheEnvelope) {
  auto r = request(port(), http::verb::post, "/api/v1/tokens", admin(), R"({"name": "x",)");
  ASSERT_TRUE(is_error(r, 400, "invalid_json"));
  EXPECT_TRUE(r.body_json()["error"]["details"]["byte"].is_number());
  EXPECT_TRUE(is_error(request(port(), http::verb::post, "/api/v1/tokens", admin(),
                               R"({"name":"x","role":"viewer"})", "text/plain"),
                       415, "unsupported_media_type"));
  EXPECT_TRUE(is_error(request(port(), http::verb::post, "/api/v1/tokens", admin(), "[1]"), 400,
                       "invalid_json"));
}

}  // namespace
}  // namespace cranio::testing
