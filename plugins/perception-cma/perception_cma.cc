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

#include "perception/abf.h"
#include "perception/cma_engine.h"
#include "perception/evaluate.h"
#include "perception/plugin_support.h"

namespace {

using nlohmann::json;
using namespace cranio::perception;

class CmaPerception {
 public:
  explicit CmaPerception(std::string_view config) {
    const json c = parse_plugin_config(config, {"model", "abf", "features"}, "cma perception");
    const std::string path = c.value("model", std::string(CRANIO_DEFAULT_MODEL));
    const FeatureConfig sensors = FeatureConfig::from_json(c.value("features", json::object()));
    const ModelFile model = load_model_for(path, "cma", sensors);
    try {
      engine_ = std::make_unique<CmaEngine>(model);
    } catch (const ModelFileError& e) {
      throw std::invalid_argument(path + ": " + e.what());
    }
    abf_ = std::make_unique<AdaptiveBayesianFilter>(
        AbfParams::from_json(c.value("abf", json::object()), abf_params(model)));
    features_ = std::make_unique<StreamingFeatures>(sensors);
    frame_.resize(static_cast<size_t>(sensors.frame_dim()));
  }

  void reset() {
    engine_->reset();
    abf_->reset();
    features_->reset();
  }

  CranioStatus step(const CranioSensorFrame* f, CranioPerceptionOutput* out, CranioError* error) {
    if (const CranioStatus st = check_step(f, out, features_->config(), error); st != CRANIO_OK)
      return st;
    features_->push(to_samples(*f), frame_.data());
    Belief o;
    engine_->step(frame_.data(), o.data());
    out->state = static_cast<CranioBoneState>(abf_->step(o));
    for (size_t i = 0; i < kNumStates; ++i) {
      out->raw_posterior[i] = o[i];
      out->belief[i] = abf_->belief()[i];
    }
    out->locked = abf_->locked();
    return CRANIO_OK;
  }

 private:
  std::unique_ptr<CmaEngine> engine_;
  std::unique_ptr<AdaptiveBayesianFilter> abf_;
  std::unique_ptr<StreamingFeatures> features_;
  std::vector<float> frame_;
};

const CranioPerceptionApi kApi = PerceptionTrampolines<CmaPerception>::api;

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
