// GET /api/v1/audit: the audit trail, newest first, paged by id.
#include <charconv>

#include "services.h"

namespace cranio::server {
namespace {

int64_t int_query(const RequestContext& ctx, const std::string& key, int64_t fallback, int64_t lo,
                  int64_t hi) {
  auto text = ctx.query_param(key);
  if (!text) return fallback;
  int64_t v = 0;
  auto [ptr, ec] = std::from_chars(text->data(), text->data() + text->size(), v);
  if (ec != std::errc() || ptr != text->data() + text->size() || v < lo || v > hi)
    throw ApiError(http::status::bad_request, "bad_parameter",
                   "query '" + key + "' must be an integer in [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "]",
                   {{"parameter", key}, {"value", *text}});
  return v;
}

}  // namespace

json audit_entry_json(const storage::AuditEntry& e) {
  json details = json::parse(e.details, nullptr, false);
  return {{"id", e.id},
          {"at", e.at},
          {"token_id", e.token_id ? json(*e.token_id) : json()},
          {"actor", e.actor},
          {"action", e.action},
          {"target", e.target},
          {"outcome", e.outcome},
          {"details", details.is_discarded() ? json::object() : details}};
}

void register_audit_routes(Router& router, Services& s) {
  router.add(http::verb::get, "/api/v1/audit", auth::Role::kAdmin, [&s](RequestContext& ctx) {
    const int limit = static_cast<int>(int_query(ctx, "limit", 100, 1, 1000));
    std::optional<int64_t> before;
    if (ctx.query_param("before")) before = int_query(ctx, "before", 0, 1, INT64_MAX);
    json items = json::array();
    for (const auto& e : s.audit.list(limit, before)) items.push_back(audit_entry_json(e));
    return ctx.reply(http::status::ok, {{"items", items}});
  });
}

}  // namespace cranio::server
