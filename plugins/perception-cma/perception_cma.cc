// Perception plugin "cma": the CMA-TCN-Transformer (paper §IV-B) from a model file written by
// cranio-train, then Algorithm 1. Configuration (JSON, all optional):
//   {"model": "path/to/model.cpm",          default: the model shipped in models/
//    "abf": {"tau": 0.4, …},                overrides of the model's tuned ABF settings
//    "features": {"audio_rate_hz": 48000}}  what the sensors deliver; the model must match
// A model whose feature configuration differs from the sensors' is refused at create, naming
// the field. step() allocates nothing and takes no lock once the instance exists.
#include <cranio/plugin.hpp>

#include <nlohmann/json.hpp>
#include <vector>

#include "perception/cma_pipeline.h"
#include "perception/evaluate.h"
#include "perception/plugin_support.h"

namespace {

using nlohmann::json;
using namespace cranio::perception;

class CmaPerception {
 public:
  explicit CmaPerception(std::string_view config) {
    const json c = parse_plugin_config(config, {"model", "abf", "features"}, "cma perception");
    const std::string path =
        c.value("model", shipped_model_path("cma-craniotomy.cpm", CRANIO_DEFAULT_MODEL));
    const FeatureConfig sensors = FeatureConfig::from_json(c.value("features", json::object()));
    const ModelFile model = load_model_for(path, "cma", sensors);
    const AbfParams abf = AbfParams::from_json(c.value("abf", json::object()), abf_params(model));
    try {
      pipeline_ = std::make_unique<CmaPipeline>(model, sensors, abf);
    } catch (const ModelFileError& e) {
      throw std::invalid_argument(path + ": " + e.what());
    }
  }

  void reset() { pipeline_->reset(); }
  void rearm() { pipeline_->rearm(); }

  CranioStatus step(const CranioSensorFrame* f, CranioPerceptionOutput* out, CranioError* error) {
    if (const CranioStatus st = check_step(f, out, pipeline_->features(), error); st != CRANIO_OK)
      return st;
    out->state = static_cast<CranioBoneState>(pipeline_->step(to_samples(*f)));
    for (size_t i = 0; i < kNumStates; ++i) {
      out->raw_posterior[i] = pipeline_->raw()[i];
      out->belief[i] = pipeline_->filter().belief()[i];
    }
    out->locked = pipeline_->filter().locked();
    return CRANIO_OK;
  }

 private:
  std::unique_ptr<CmaPipeline> pipeline_;
};

const CranioPerceptionApi kApi = cranio::plugin::PerceptionTrampolines<CmaPerception>::api();

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_PERCEPTION,
    0,
    "cma",
    "1.0.0",
    "CMA-TCN-Transformer over force, sound and progress with the adaptive Bayesian filter "
    "(Le et al., Sec. IV-B, Algorithm 1)",
    nullptr,
    nullptr,
    cranio::plugin::create_instance<CmaPerception>,
    cranio::plugin::destroy_instance<CmaPerception>,
    cranio::plugin::free_buffer,
    &kApi,
};

}  // namespace

extern "C" CRANIO_PLUGIN_EXPORT const CranioPluginDescriptor* cranio_plugin_entry(void) {
  return &kDescriptor;
}
