// One cycle of the CMA perception as it runs live: features from the cycle's samples, the
// streaming network, Algorithm 1. Shared by the "cma" plugin and the simulated closed loop, so
// both run exactly the same chain. step() allocates nothing.
#pragma once

#include "perception/abf.h"
#include "perception/cma_engine.h"
#include "perception/features.h"

namespace cranio::perception {

class CmaPipeline {
 public:
  // `sensors`: what the samples are (must match the model: see load_model_for).
  CmaPipeline(const ModelFile& model, const FeatureConfig& sensors, const AbfParams& abf)
      : features_(sensors),
        engine_(model),
        abf_(abf),
        frame_(static_cast<size_t>(sensors.frame_dim())) {}

  void reset() {
    features_.reset();
    engine_.reset();
    abf_.reset();
  }
  // The executor refused the lock: the filter only (the network keeps its history).
  void rearm() { abf_.rearm(); }
  // Returns s_t; raw() and filter() hold O_t and the ABF afterwards.
  int step(const CycleSamples& samples) {
    features_.push(samples, frame_.data());
    engine_.step(frame_.data(), raw_.data());
    return abf_.step(raw_);
  }

  const Belief& raw() const { return raw_; }
  const AdaptiveBayesianFilter& filter() const { return abf_; }
  const FeatureConfig& features() const { return features_.config(); }

 private:
  StreamingFeatures features_;
  CmaEngine engine_;
  AdaptiveBayesianFilter abf_;
  std::vector<float> frame_;
  Belief raw_{};
};

}  // namespace cranio::perception
