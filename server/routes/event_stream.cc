// WebSocket /api/v1/events: a hello snapshot, then, as they are written, every audit entry
// (admins, like GET /audit) or a "change" notice without actor or details (everyone else).
#include "cranio/version.h"
#include "log.h"
#include "services.h"
#include "util/bounded_json.h"

namespace cranio::server {

void register_event_stream(Router& router, Services& s) {
  router.add_websocket(
      "/api/v1/events", auth::Role::kViewer,
      [&s](RequestContext& ctx, const std::shared_ptr<WebSocketSession>& ws) {
        const bool admin = ctx.token() && ctx.token()->role == auth::Role::kAdmin;
        json hello = {{"type", "hello"},      {"server", "craniod"},
                      {"version", kVersion},  {"api_version", kApiVersion},
                      {"actor", ctx.actor()}, {"audit", admin}};
        ws->send(std::make_shared<const std::string>(hello.dump()));
        std::weak_ptr<WebSocketSession> weak = ws;
        // Clients may send {"type":"ping"}; anything else gets an error frame.
        ws->on_text([weak](const std::string& text) {
          auto self = weak.lock();
          if (!self) return;
          json msg = parse_bounded_json_or_discarded(text);
          json reply;
          if (!msg.is_discarded() && msg.is_object() && msg.value("type", "") == "ping")
            reply = {{"type", "pong"}};
          else
            reply = error_body("bad_message", "expected {\"type\":\"ping\"}", json::object());
          self->send(std::make_shared<const std::string>(reply.dump()));
        });
        s.hub.subscribe(admin ? kAuditTopic : kChangeTopic, ws);
      });
}

}  // namespace cranio::server
