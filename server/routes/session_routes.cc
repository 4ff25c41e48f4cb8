// Sessions: create (arms the cell), start / pause / resume / abort / acknowledge, the e-stop,
// events, the recording, and the live WebSocket.
#include <fstream>
#include <sstream>

#include "http/websocket_session.h"
#include "services.h"
#include "session/replay.h"
#include "session/session_manager.h"
#include "util/bounded_json.h"
#include "util/clock.h"
#include "util/hash.h"

namespace cranio::server {
namespace {

json session_or_404(Services& s, int64_t id) {
  auto found = s.sessions.store().get(id);
  if (!found)
    throw ApiError(http::status::not_found, "not_found", "no session " + std::to_string(id),
                   {{"id", id}});
  if (auto live = s.sessions.live(id)) (*found)["state"] = live->state();
  return *found;
}

}  // namespace

void register_session_routes(Router& router, Services& s) {
  router.add(
      http::verb::post, "/api/v1/sessions", auth::Role::kOperator, [&s](RequestContext& ctx) {
        const bool admin =
            ctx.token() && auth::role_at_least(ctx.token()->role, auth::Role::kAdmin);
        const auto created = s.sessions.create(ctx.json_body(), {ctx.token_id(), admin});
        const json& out = created.session;
        const std::string target = "session/" + std::to_string(out["id"].get<int64_t>());
        s.record(ctx, "session.create", target,
                 {{"plan_id", out["plan_id"]}, {"state", out["state"]}});
        // Each override is its own audited action: who placed the model by hand, who
        // accepted a poor registration.
        for (const auto& o : created.overrides)
          s.record(ctx, "session.override", target,
                   {{"override", o}, {"simulated", out["config"].value("simulated", false)}});
        return ctx.reply(http::status::created, out);
      });
  router.add(http::verb::get, "/api/v1/sessions", auth::Role::kViewer, [&s](RequestContext& ctx) {
    int limit = 50;
    std::optional<int64_t> before;
    if (auto l = ctx.query_param("limit")) {
      try {
        limit = std::stoi(*l);
      } catch (const std::exception&) {
        limit = -1;
      }
      if (limit < 1 || limit > 500)
        throw ApiError(http::status::bad_request, "bad_query", "limit must be 1..500",
                       {{"field", "limit"}});
    }
    if (auto b = ctx.query_param("before")) {
      try {
        before = std::stoll(*b);
      } catch (const std::exception&) {
        throw ApiError(http::status::bad_request, "bad_query", "before must be a session id",
                       {{"field", "before"}});
      }
    }
    json items = json::array();
    for (auto& row : s.sessions.store().list(limit, before)) {
      if (auto live = s.sessions.live(row["id"].get<int64_t>())) row["state"] = live->state();
      items.push_back(std::move(row));
    }
    return ctx.reply(http::status::ok, {{"items", items}});
  });
  router.add(http::verb::get, "/api/v1/sessions/{id}", auth::Role::kViewer,
             [&s](RequestContext& ctx) {
               return ctx.reply(http::status::ok, session_or_404(s, ctx.param_id("id")));
             });
  for (const char* what : {"start", "pause", "resume", "abort", "acknowledge"}) {
    router.add(http::verb::post, std::string("/api/v1/sessions/{id}/") + what,
               auth::Role::kOperator, [&s, what](RequestContext& ctx) {
                 const int64_t id = ctx.param_id("id");
                 const json out = s.sessions.command(id, what);
                 s.record(ctx, std::string("session.") + what, "session/" + std::to_string(id),
                          {{"state", out["state"]}});
                 return ctx.reply(http::status::ok, out);
               });
  }
  router.add(http::verb::get, "/api/v1/sessions/{id}/events", auth::Role::kViewer,
             [&s](RequestContext& ctx) {
               const int64_t id = ctx.param_id("id");
               session_or_404(s, id);
               int64_t after = 0;
               if (auto a = ctx.query_param("after")) {
                 try {
                   after = std::stoll(*a);
                 } catch (const std::exception&) {
                   throw ApiError(http::status::bad_request, "bad_query",
                                  "after must be an event id", {{"field", "after"}});
                 }
               }
               json items = json::array();
               for (const auto& e : s.sessions.store().events(id, after))
                 items.push_back(session::event_json(e));
               return ctx.reply(http::status::ok, {{"items", items}});
             });
  router.add(http::verb::get, "/api/v1/sessions/{id}/recording", auth::Role::kViewer,
             [&s](RequestContext& ctx) {
               const int64_t id = ctx.param_id("id");
               const json session = session_or_404(s, id);
               const auto file = s.sessions.store().recording_file(id);
               if (!file)
                 throw ApiError(
                     http::status::not_found, "no_recording",
                     "session " + std::to_string(id) + " has no finished recording" +
                         (session::is_live_state(session["state"])
                              ? " yet (it is " + session["state"].get<std::string>() + ")"
                              : ""),
                     {{"state", session["state"]}});
               std::ifstream in(*file, std::ios::binary);
               if (!in)
                 throw ApiError(http::status::not_found, "no_recording",
                                "the recording file of session " + std::to_string(id) +
                                    " is missing from the data folder");
               std::ostringstream bytes;
               bytes << in.rdbuf();
               std::string body = bytes.str();
               const std::string etag = sha256_hex(body);
               auto res = bytes_response(ctx.request(), "application/vnd.cranio.recording", etag,
                                         std::move(body));
               res.set(http::field::content_disposition,
                       "attachment; filename=\"session-" + std::to_string(id) + ".crec\"");
               return res;
             });
  // Any authenticated role may stop the robot. Answered on the I/O thread with no lock and no
  // disk: the audit entry is written afterwards by a worker.
  router.add_inline(http::verb::post, "/api/v1/estop", auth::Role::kViewer,
                    [&s](RequestContext& ctx) {
                      json out = s.sessions.estop();
                      out["at"] = utc_now_iso8601();
                      s.defer([&s, token = ctx.token_id(), actor = ctx.actor(), out] {
                        s.audit.append(token, actor, "estop", "cell", "ok", out.dump());
                      });
                      return ctx.reply(http::status::ok, out);
                    });

  router.add_websocket(
      "/api/v1/sessions/{id}/live", auth::Role::kViewer,
      [&s](RequestContext& ctx, const std::shared_ptr<WebSocketSession>& ws) {
        const int64_t id = ctx.param_id("id");
        double hz = 20;
        if (auto r = ctx.query_param("rate_hz")) {
          try {
            hz = std::stod(*r);
          } catch (const std::exception&) {
            hz = -1;
          }
        }
        auto live = s.sessions.live(id);
        auto send = [&ws](const json& j) {
          ws->send(std::make_shared<const std::string>(j.dump()));
        };
        if (!(hz > 0 && hz <= 100)) {
          send(error_body("bad_query", "rate_hz must be in (0, 100]", {{"field", "rate_hz"}}));
          ws->close(websocket::close_code::policy_error);
          return;
        }
        if (ctx.query_param("replay").value_or("") == "1") {
          auto record = s.sessions.store().get(id);
          const auto file = s.sessions.store().recording_file(id);
          double speed = 10;
          if (auto sp = ctx.query_param("speed")) speed = std::atof(sp->c_str());
          if (!record || !file || live || !(speed >= 0.1 && speed <= 1000)) {
            send(error_body("no_recording",
                            !record ? "no session " + std::to_string(id)
                            : live  ? "the session is still live: watch it, replay it later"
                            : !file ? "the session has no finished recording"
                                    : "speed must be in [0.1, 1000]",
                            {{"id", id}}));
            ws->close(websocket::close_code::policy_error);
            return;
          }
          if (!session::start_replay(ws, *record, *file, hz, speed)) {
            send(error_body("busy", "too many replays running; try again shortly", {}));
            ws->close(websocket::close_code::try_again_later);
          }
          return;
        }
        if (!live) {
          // Ended (or unknown): the record and its events, then the end.
          auto record = s.sessions.store().get(id);
          if (!record) {
            send(error_body("not_found", "no session " + std::to_string(id), {{"id", id}}));
            ws->close(websocket::close_code::policy_error);
            return;
          }
          json events = json::array();
          for (const auto& e : s.sessions.store().events(id))
            events.push_back(session::event_json(e));
          send(
              {{"type", "snapshot"}, {"session", *record}, {"events", events}, {"frame", nullptr}});
          send({{"type", "end"}, {"session", *record}});
          ws->close(websocket::close_code::normal);
          return;
        }
        std::weak_ptr<session::LiveSession> weak_live = live;
        std::weak_ptr<WebSocketSession> weak_ws = ws;
        // {"type":"rate","hz":50} changes the rate; {"type":"ping"} is answered.
        ws->on_text([weak_live, weak_ws](const std::string& text) {
          auto self = weak_ws.lock();
          if (!self) return;
          const json msg = parse_bounded_json_or_discarded(text);
          json reply;
          if (msg.is_object() && msg.value("type", "") == "ping") {
            reply = {{"type", "pong"}};
          } else if (msg.is_object() && msg.value("type", "") == "rate" && msg.contains("hz") &&
                     msg["hz"].is_number() && msg["hz"].get<double>() > 0 &&
                     msg["hz"].get<double>() <= 100) {
            if (auto l = weak_live.lock()) l->set_rate(self.get(), msg["hz"].get<double>());
            reply = {{"type", "rate"}, {"hz", msg["hz"]}};
          } else {
            reply = error_body("bad_message",
                               "expected {\"type\":\"ping\"} or {\"type\":\"rate\",\"hz\":1..100}",
                               json::object());
          }
          self->send(std::make_shared<const std::string>(reply.dump()));
        });
        live->subscribe(ws, hz);
      });
}

}  // namespace cranio::server
