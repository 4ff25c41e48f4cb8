// Example planner plugin: it does not plan a craniotomy; it reports the mesh it is given
// (vertex and triangle counts, bounding box in mm, optionally scaled). It shows every part of
// the contract: descriptor, instance lifetime, JSON config, result buffers, errors.
#include <cranio/plugin.hpp>

#include <algorithm>
#include <limits>
#include <nlohmann/json.hpp>

namespace {

using cranio::plugin::Error;
using nlohmann::json;

class MeshStats {
 public:
  explicit MeshStats(std::string_view config) {
    if (config.empty()) return;
    const json j = json::parse(config, nullptr, false);
    if (j.is_discarded() || !j.is_object())
      throw std::invalid_argument("configuration must be a JSON object");
    scale_ = j.value("scale", 1.0);
    if (!(scale_ > 0)) throw std::invalid_argument("'scale' must be > 0");
  }

  std::string run(const CranioMesh& mesh) const {
    if (mesh.vertex_count == 0 || mesh.triangle_count == 0 || !mesh.vertices_mm || !mesh.triangles)
      throw std::invalid_argument("mesh has no triangles");
    double lo[3], hi[3];
    std::fill(lo, lo + 3, std::numeric_limits<double>::infinity());
    std::fill(hi, hi + 3, -std::numeric_limits<double>::infinity());
    for (uint64_t i = 0; i < mesh.vertex_count; ++i)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], scale_ * mesh.vertices_mm[3 * i + k]);
        hi[k] = std::max(hi[k], scale_ * mesh.vertices_mm[3 * i + k]);
      }
    for (uint64_t t = 0; t < 3 * mesh.triangle_count; ++t)
      if (mesh.triangles[t] >= mesh.vertex_count)
        throw std::invalid_argument("triangle " + std::to_string(t / 3) +
                                    " refers to a vertex that does not exist");
    return json{{"vertices", mesh.vertex_count},
                {"triangles", mesh.triangle_count},
                {"bbox_min_mm", {lo[0], lo[1], lo[2]}},
                {"bbox_max_mm", {hi[0], hi[1], hi[2]}}}
        .dump();
  }

 private:
  double scale_ = 1.0;
};

CranioStatus plan(void* self, const CranioMesh* mesh, const char*, size_t, CranioBuffer* result,
                  CranioError* error) {
  return cranio::plugin::guard(error, [&] {
    if (mesh == nullptr) throw std::invalid_argument("mesh is null");
    cranio::plugin::fill_buffer(result, cranio::plugin::self<MeshStats>(self).run(*mesh));
  });
}

const CranioPlannerApi kApi = {sizeof(CranioPlannerApi), plan};

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_PLANNER,
    0,
    "example-mesh-stats",
    "1.0.0",
    "Example out-of-tree planner: reports mesh size and bounding box",
    nullptr,  // init
    nullptr,  // shutdown
    cranio::plugin::create_instance<MeshStats>,
    cranio::plugin::destroy_instance<MeshStats>,
    cranio::plugin::free_buffer,
    &kApi,
};

}  // namespace

extern "C" CRANIO_PLUGIN_EXPORT const CranioPluginDescriptor* cranio_plugin_entry(void) {
  return &kDescriptor;
}
