// Perception plugin "force-threshold": the classic force-drop breakthrough detector
// (Ong & Bouazza-Marouf 1999 style, perception/threshold_detector.h), the baseline the network
// is compared against. Configuration (JSON, all optional):
//   {"model": "path/to/threshold.cpm",   default: the tuned settings shipped in models/
//    "threshold": {"drop_fraction": 0.5, …}, "features": {…}}
// It knows no layers: it reports air, outer cortical (cutting) or breakthrough, as a one-hot
// posterior and belief, and latches breakthrough.
#include <cranio/plugin.hpp>

#include <nlohmann/json.hpp>
#include <vector>

#include "perception/evaluate.h"
#include "perception/plugin_support.h"
#include "perception/threshold_detector.h"

namespace {

using nlohmann::json;
using namespace cranio::perception;

class ThresholdPerception {
 public:
  explicit ThresholdPerception(std::string_view config) {
    const json c =
        parse_plugin_config(config, {"model", "threshold", "features"}, "force-threshold");
    const std::string path =
        c.value("model", shipped_model_path("force-threshold.cpm", CRANIO_DEFAULT_THRESHOLD_MODEL));
    const FeatureConfig sensors = FeatureConfig::from_json(c.value("features", json::object()));
    const ModelFile model = load_model_for(path, "threshold", sensors);
    json params = model.meta.value("threshold", json::object());
    params.update(c.value("threshold", json::object()));
    detector_ = ThresholdDetector(ThresholdParams::from_json(params));
    features_ = std::make_unique<StreamingFeatures>(sensors);
    frame_.resize(static_cast<size_t>(sensors.frame_dim()));
  }

  void reset() {
    detector_.reset();
    features_->reset();
  }

  CranioStatus step(const CranioSensorFrame* f, CranioPerceptionOutput* out, CranioError* error) {
    if (const CranioStatus st = check_step(f, out, features_->config(), error); st != CRANIO_OK)
      return st;
    features_->push(to_samples(*f), frame_.data());
    const int s = detector_.step(frame_[6]);  // force_norm_N
    out->state = static_cast<CranioBoneState>(s);
    for (int i = 0; i < kNumStates; ++i) out->raw_posterior[i] = out->belief[i] = i == s ? 1 : 0;
    out->locked = detector_.locked();
    return CRANIO_OK;
  }

 private:
  ThresholdDetector detector_;
  std::unique_ptr<StreamingFeatures> features_;
  std::vector<float> frame_;
};

const CranioPerceptionApi kApi = cranio::plugin::PerceptionTrampolines<ThresholdPerception>::api();

const CranioPluginDescriptor kDescriptor = {
    sizeof(CranioPluginDescriptor),
    CRANIO_ABI_VERSION_MAJOR,
    CRANIO_ABI_VERSION_MINOR,
    CRANIO_KIND_PERCEPTION,
    0,
    "force-threshold",
    "1.0.0",
    "Classic force-drop breakthrough detector (baseline, Ong & Bouazza-Marouf 1999 style)",
    nullptr,
    nullptr,
    cranio::plugin::create_instance<ThresholdPerception>,
    cranio::plugin::destroy_instance<ThresholdPerception>,
    cranio::plugin::free_buffer,
    &kApi,
};

}  // namespace

extern "C" CRANIO_PLUGIN_EXPORT const CranioPluginDescriptor* cranio_plugin_entry(void) {
  return &kDescriptor;
}
