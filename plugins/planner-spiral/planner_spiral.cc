// Planner plugin "spiral": the paper's dual-contour adaptive spiral (§IV-A), from core.
// Request and result JSON are those of core/planning/plan_json.h. On a plan that cannot be
// made it returns CRANIO_ERROR_INVALID_ARGUMENT with the message and, in the result buffer,
// {"code": …, "message": …, "details": {…}} so the caller can say which field or φ range.
#include <cranio/plugin.hpp>

#include <nlohmann/json.hpp>

#include "planning/plan_json.h"
#include "planning/planner.h"

namespace {

using cranio::plugin::Error;
using nlohmann::json;

class SpiralPlanner {
 public:
  explicit SpiralPlanner(std::string_view config) {
    if (config.empty()) return;
    const json j = json::parse(config, nullptr, false);
    if (j.is_discarded() || !j.is_object())
      throw std::invalid_argument("spiral planner configuration must be a JSON object");
    for (const auto& [key, value] : j.items())
      throw std::invalid_argument("spiral planner takes no configuration; unknown key '" + key + "'");
  }

  CranioStatus plan(const CranioMesh& mesh, std::string_view request, CranioBuffer* out,
                    CranioError* error) const {
    if (mesh.vertex_count == 0 || mesh.triangle_count == 0 || !mesh.vertices_mm || !mesh.triangles)
      throw std::invalid_argument("mesh has no triangles");
    const json req_json = json::parse(request, nullptr, false);
    if (req_json.is_discarded()) throw std::invalid_argument("plan request is not valid JSON");
    cranio::geometry::TriangleMesh m;
    m.vertices_mm.resize(mesh.vertex_count);
    for (uint64_t i = 0; i < mesh.vertex_count; ++i)
      m.vertices_mm[i] = {mesh.vertices_mm[3 * i], mesh.vertices_mm[3 * i + 1], mesh.vertices_mm[3 * i + 2]};
    m.triangles.resize(mesh.triangle_count);
    for (uint64_t t = 0; t < mesh.triangle_count; ++t) {
      for (int k = 0; k < 3; ++k) {
        const uint32_t v = mesh.triangles[3 * t + k];
        if (v >= mesh.vertex_count)
          throw std::invalid_argument("triangle " + std::to_string(t) + " refers to vertex " +
                                      std::to_string(v) + " of " + std::to_string(mesh.vertex_count));
        m.triangles[t][k] = v;
      }
    }
    try {
      const auto request_parsed = cranio::planning::request_from_json(req_json);
      const auto result = cranio::planning::plan(m, request_parsed);
      cranio::plugin::fill_buffer(out, cranio::planning::result_to_json(result, request_parsed).dump());
      return CRANIO_OK;
    } catch (const cranio::planning::PlanError& e) {
      cranio::plugin::set_error(error, e.what());
      cranio::plugin::fill_buffer(
          out, json{{"code", e.code()}, {"message", e.what()}, {"details", e.details()}}.dump());
      return CRANIO_ERROR_INVALID_ARGUMENT;
    }
  }
};

CranioStatus plan(void* self, const CranioMesh* mesh, const char* request, size_t size,
                  CranioBuffer* out, CranioError* error) {
  return cranio::plugin::guard(error, [&] {
    if (mesh == nullptr) throw std::invalid_argument("mesh is null");
    return cranio::plugin::self<SpiralPlanner>(self).plan(
        *mesh, request ? std::string_view(request, size) : std::string_view(), out, error);
  });
}

const CranioPlannerApi kApi = {sizeof(CranioPlannerApi), plan};

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_PLANNER,
    0,
    "spiral",
    "1.0.0",
    "Dual-contour adaptive spiral planner (Le et al., Sec. IV-A): T_main + T_aux",
    nullptr,
    nullptr,
    cranio::plugin::create_instance<SpiralPlanner>,
    cranio::plugin::destroy_instance<SpiralPlanner>,
    cranio::plugin::free_buffer,
    &kApi,
};

}  // namespace

extern "C" CRANIO_PLUGIN_EXPORT const CranioPluginDescriptor* cranio_plugin_entry(void) {
  return &kDescriptor;
}
