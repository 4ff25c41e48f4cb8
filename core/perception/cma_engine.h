// The CMA-TCN-Transformer for the control cycle: the trained weights from a model file, run
// with Eigen on buffers sized once at load. The convolutional branches stream (one new column
// per cycle, their history in ring buffers); the attention stages run over the last `window`
// frames. step() performs no heap allocation and takes no lock.
//
// Semantics match train::CmaNet on a chunk whose frames before the run start are zero after
// normalisation: reset() streams chunk − 1 such frames, so the first real cycle already sees
// the same window the network was trained on.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "perception/features.h"
#include "perception/model_file.h"
#include "perception/net_config.h"

namespace cranio::perception {

class CmaEngine {
 public:
  // Throws ModelFileError (or std::invalid_argument) naming what does not fit.
  explicit CmaEngine(const ModelFile& model);
  ~CmaEngine();
  CmaEngine(const CmaEngine&) = delete;
  CmaEngine& operator=(const CmaEngine&) = delete;

  void reset();
  // raw_frame: the unnormalised feature frame of this cycle (FeatureConfig::frame_dim floats).
  // posterior: the network's O_t over the 5 states, sums to 1.
  void step(const float* raw_frame, double* posterior);

  const NetConfig& net() const { return net_; }
  const FeatureConfig& features() const { return features_; }

  struct Impl;

 private:
  void advance(const float* normalised_frame);  // one frame through branches and window
  void attend(double* posterior);

  NetConfig net_;
  FeatureConfig features_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cranio::perception
