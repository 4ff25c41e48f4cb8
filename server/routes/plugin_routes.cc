// GET /api/v1/plugins: what loaded, and what was refused and why.
#include "services.h"

namespace cranio::server {

void register_plugin_routes(Router& router, Services& s) {
  router.add(http::verb::get, "/api/v1/plugins", auth::Role::kViewer, [&s](RequestContext& ctx) {
    json out = s.plugins.to_json();
    if (auto kind = ctx.query_param("kind")) {
      if (!plugins::parse_kind(*kind))
        throw ApiError(http::status::bad_request, "bad_parameter",
                       "query 'kind' must be planner, perception, executor or hardware",
                       {{"parameter", "kind"}, {"value", *kind}});
      json filtered = json::array();
      for (const auto& p : out["loaded"])
        if (p["kind"].get<std::string>() == std::string(*kind)) filtered.push_back(p);
      out["loaded"] = filtered;
    }
    return ctx.reply(http::status::ok, out);
  });
}

}  // namespace cranio::server
