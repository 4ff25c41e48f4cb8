// Body and header limits, and malformed HTTP: the envelope, and the server stays up.
#include "server_fixture.h"

namespace cranio::testing {
namespace {

using LimitsTest = ServerTest;

TEST_F(LimitsTest, OversizedBodyIs413BeforeTheBodyIsRead) {
  const std::string token = token_with_role("planner");
  auto r = request(port(), http::verb::post, "/api/v1/blobs", token, std::string(2 << 20, 'x'),
                   "application/octet-stream");
  ASSERT_TRUE(is_error(r, 413, "payload_too_large"));
  EXPECT_EQ(r.body_json()["error"]["details"]["limit_bytes"], 1048576);
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

TEST_F(LimitsTest, OversizedJsonBodyIs413) {
  const std::string big = R"({"name":")" + std::string(100000, 'a') + R"(","role":"viewer"})";
  EXPECT_TRUE(is_error(request(port(), http::verb::post, "/api/v1/tokens", admin(), big), 413,
                       "payload_too_large"));
}

TEST_F(LimitsTest, Expect100ContinueIsRefusedEarlyWhenTooLarge) {
  const std::string reply = raw_exchange(
      port(),
      "POST /api/v1/blobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n"
      "Authorization: Bearer " +
          token_with_role("planner") +
          "\r\nContent-Length: 99999999\r\nExpect: 100-continue\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 413", 0), 0u) << reply;
}

TEST_F(LimitsTest, OversizedHeadersAre431) {
  auto r = request(port(), http::verb::get, "/api/v1/system", "", "", "",
                   {{"X-Padding", std::string(10000, 'p')}});
  EXPECT_TRUE(is_error(r, 431, "header_too_large"));
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

TEST_F(LimitsTest, MalformedHttpIs400AndTheServerStaysUp) {
  const std::string reply = raw_exchange(port(), "BLAH\x01 /x HTTP/9.9\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << reply;
  EXPECT_NE(reply.find("\"error\""), std::string::npos);
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

TEST_F(LimitsTest, KeepAliveServesSeveralRequestsOnOneConnection) {
  const std::string one = "GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n";
  const std::string reply = raw_exchange(
      port(), one + one + "GET /api/v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  size_t count = 0;
  for (size_t at = reply.find("HTTP/1.1 200"); at != std::string::npos;
       at = reply.find("HTTP/1.1 200", at + 1))
    ++count;
  EXPECT_EQ(count, 3u) << reply;
}

}  // namespace
}  // namespace cranio::testing
