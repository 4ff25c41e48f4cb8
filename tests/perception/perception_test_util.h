// Small networks and exports shared by the perception tests.
#pragma once

#include "perception/features.h"
#include "perception/model_file.h"
#include "perception/net_config.h"
#include "perception/train/cma_net.h"
#include "perception/train/trainer.h"

namespace cranio::perception {

inline NetConfig small_net(Modalities m) {
  NetConfig c;
  c.modalities = m;
  c.window = 12;
  c.d_model = 16;
  c.heads = 2;
  c.ffn = 24;
  c.tcn_levels = 2;
  c.dropout = 0;
  return c;
}

// BatchNorm starts at mean 0 / var 1; give it something to get wrong.
inline void randomize_batchnorm(train::CmaNet& net) {
  torch::NoGradGuard g;
  net->td->bn->running_mean.uniform_(-0.5, 0.5);
  net->td->bn->running_var.uniform_(0.5, 2.0);
  net->td->bn->weight.uniform_(0.5, 1.5);
  net->td->bn->bias.uniform_(-0.2, 0.2);
}

inline ModelFile export_for_test(train::CmaNet& net, const NetConfig& c, const FeatureConfig& f) {
  ModelFile m;
  m.meta = {{"kind", "cma"},
            {"net", c.to_json()},
            {"features", f.to_json()},
            {"normalization",
             {{"mean", std::vector<float>(static_cast<size_t>(f.frame_dim()), 0.0f)},
              {"std", std::vector<float>(static_cast<size_t>(f.frame_dim()), 1.0f)}}}};
  train::export_tensors(net, &m);
  return m;
}

}  // namespace cranio::perception
