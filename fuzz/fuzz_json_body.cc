// The JSON body of every route: each handler reads it through RequestContext::json_body, the
// one place where the size, depth, syntax and number checks are made. A body that passes must
// survive what handlers do with it (copy, compare, dump).
#include <cstddef>
#include <cstdint>
#include <string>

#include "http/router.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cranio::server;
  Request req{http::verb::post, "/api/v1/plans", 11};
  req.set(http::field::content_type, "application/json");
  req.body().assign(reinterpret_cast<const char*>(data), size);
  RequestContext ctx(req, "/api/v1/plans", {}, 1u << 20);
  try {
    const json& body = ctx.json_body();
    const json copy = body;
    if (copy != body) __builtin_trap();
    (void)copy.dump();
  } catch (const ApiError& e) {
    if (static_cast<int>(e.status()) >= 500) __builtin_trap();
  }
  return 0;
}
