// Tokens: who may do what. Admins create and revoke; everyone may ask who they are.
#include "services.h"

namespace cranio::server {
namespace {

json token_json(const auth::TokenInfo& t) {
  return {{"id", t.id},
          {"name", t.name},
          {"role", auth::role_name(t.role)},
          {"prefix", t.prefix},
          {"created_at", t.created_at},
          {"created_by", t.created_by ? json(*t.created_by) : json()},
          {"revoked_at", t.revoked_at ? json(*t.revoked_at) : json()}};
}

std::string require_name(const json& body) {
  if (!body.contains("name"))
    throw ApiError(http::status::unprocessable_entity, "validation_failed",
                   "field 'name' is required", {{"field", "name"}});
  const json& n = body["name"];
  if (!n.is_string() || n.get<std::string>().empty() || n.get<std::string>().size() > 100)
    throw ApiError(http::status::unprocessable_entity, "validation_failed",
                   "field 'name' must be a string of 1 to 100 characters", {{"field", "name"}});
  return n.get<std::string>();
}

auth::Role require_role(const json& body) {
  if (!body.contains("role"))
    throw ApiError(http::status::unprocessable_entity, "validation_failed",
                   "field 'role' is required", {{"field", "role"}});
  const json& r = body["role"];
  auto role = r.is_string() ? auth::parse_role(r.get<std::string>()) : std::nullopt;
  if (!role)
    throw ApiError(http::status::unprocessable_entity, "validation_failed",
                   "field 'role' must be one of viewer, planner, operator, admin",
                   {{"field", "role"}, {"allowed", {"viewer", "planner", "operator", "admin"}}});
  return *role;
}

}  // namespace

void register_token_routes(Router& router, Services& s) {
  router.add(http::verb::get, "/api/v1/me", auth::Role::kViewer, [](RequestContext& ctx) {
    return ctx.reply(http::status::ok, token_json(*ctx.token()));
  });

  router.add(http::verb::get, "/api/v1/tokens", auth::Role::kAdmin, [&s](RequestContext& ctx) {
    json items = json::array();
    for (const auto& t : s.tokens.list()) items.push_back(token_json(t));
    return ctx.reply(http::status::ok, {{"items", items}});
  });

  router.add(http::verb::post, "/api/v1/tokens", auth::Role::kAdmin, [&s](RequestContext& ctx) {
    const json& body = ctx.json_body();
    for (const auto& [key, value] : body.items())
      if (key != "name" && key != "role")
        throw ApiError(http::status::unprocessable_entity, "validation_failed",
                       "unknown field '" + key + "'", {{"field", key}});
    const std::string name = require_name(body);
    const auth::Role role = require_role(body);
    auto created = s.tokens.create(name, role, ctx.token_id());
    s.record(ctx, "token.create", "token/" + std::to_string(created.info.id),
             {{"name", name}, {"role", auth::role_name(role)}});
    json out = token_json(created.info);
    out["token"] = created.secret;  // the only time the secret is shown
    return ctx.reply(http::status::created, out);
  });

  router.add(
      http::verb::delete_, "/api/v1/tokens/{id}", auth::Role::kAdmin, [&s](RequestContext& ctx) {
        const int64_t id = ctx.param_id("id");
        auto token = s.tokens.find(id);
        if (!token)
          throw ApiError(http::status::not_found, "not_found", "no token " + std::to_string(id),
                         {{"id", id}});
        if (token->revoked_at)
          throw ApiError(http::status::conflict, "already_revoked",
                         "token " + std::to_string(id) + " was revoked at " + *token->revoked_at);
        const auto revoked = s.tokens.revoke(id);
        if (revoked == auth::TokenStore::Revoked::kLastAdmin)
          throw ApiError(http::status::conflict, "last_admin",
                         "refusing to revoke the last active admin token");
        if (revoked == auth::TokenStore::Revoked::kWasNotActive)
          throw ApiError(http::status::conflict, "already_revoked",
                         "token " + std::to_string(id) + " is already revoked");
        s.close_sockets_of(id);  // a revoked token keeps no WebSocket open
        s.record(ctx, "token.revoke", "token/" + std::to_string(id));
        return ctx.reply(http::status::ok, token_json(*s.tokens.find(id)));
      });
}

}  // namespace cranio::server
