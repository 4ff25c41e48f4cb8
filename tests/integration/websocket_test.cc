// WebSocket /api/v1/events on the same listener as HTTP.
#include "server_fixture.h"

namespace cranio::testing {
namespace {

using WebSocketTest = ServerTest;

TEST_F(WebSocketTest, SubscriberGetsHelloThenAuditEventsAsTheyHappen) {
  WsClient ws(port(), "/api/v1/events", admin());
  auto hello = ws.read();
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["api_version"], 1);
  auto created = request(port(), http::verb::post, "/api/v1/tokens", admin(),
                         R"({"name":"watched","role":"viewer"})");
  ASSERT_EQ(created.status, 201);
  auto event = ws.read();
  EXPECT_EQ(event["type"], "audit");
  EXPECT_EQ(event["entry"]["action"], "token.create");
  EXPECT_EQ(event["entry"]["details"]["name"], "watched");
}

TEST_F(WebSocketTest, TokenMayComeAsAQueryParameterForBrowsers) {
  WsClient ws(port(), "/api/v1/events?access_token=" + admin());
  EXPECT_EQ(ws.read()["type"], "hello");
  ws.write(R"({"type":"ping"})");
  EXPECT_EQ(ws.read()["type"], "pong");
  ws.write("nonsense");
  EXPECT_EQ(ws.read()["error"]["code"], "bad_message");
}

TEST_F(WebSocketTest, UpgradeWithoutTokenOrToAnUnknownPathIsRefusedWithTheEnvelope) {
  auto r = ws_refusal(port(), "/api/v1/events");
  EXPECT_EQ(r.status, 401);
  EXPECT_NE(r.body.find("unauthorized"), std::string::npos) << r.body;
  EXPECT_EQ(ws_refusal(port(), "/api/v1/nowhere?access_token=" + admin()).status, 404);
  EXPECT_EQ(request(port(), http::verb::get, "/api/v1/health").status, 200);
}

}  // namespace
}  // namespace cranio::testing
