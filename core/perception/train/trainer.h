// Trains the CMA-TCN-Transformer on trials and exports it as a model file (model_file.h).
#pragma once

#include <filesystem>
#include <functional>
#include <vector>

#include "perception/dataset.h"
#include "perception/model_file.h"
#include "perception/net_config.h"
#include "perception/train/cma_net.h"

namespace cranio::perception::train {

struct TrainOptions {
  int epochs = 30;
  int batch = 128;
  int patience = 4;  // epochs without a better validation loss before stopping
  double learning_rate = 2e-3;
  double weight_decay = 1e-4;
  uint64_t seed = 1;
  int threads = 0;  // 0: all cores
  int stride = 1;   // use every stride-th cycle as a training sample
  // …except within this many seconds of a state onset, where every cycle is used: the
  // transitions are what matters, and long spiral trials would otherwise drown them.
  double dense_near_onset_s = 0;
  // Samples later than this after the breakthrough are dropped (< 0: keep all). In an open-loop
  // spiral the tool goes on cutting bone elsewhere long after the first exposure.
  double keep_after_breakthrough_s = -1;
  int max_batches_per_epoch = 0;  // 0: the whole training set each epoch
  // Extra weight of inner-cortical samples: calling breakthrough there is the costly error
  // (the executor would leave T_main early), so it is made costlier to learn.
  double inner_cortical_weight = 2.0;
  // Warm start (DAgger rounds): begin from this model's weights and keep its input
  // normalisation, so that what the network learned still means the same; its network and
  // feature configuration must match. Null: a fresh network.
  const ModelFile* init = nullptr;
  std::filesystem::path checkpoint_dir;  // empty: no checkpoints
  bool progress = true;                  // progress bar on stderr
};

struct EpochRecord {
  double train_loss = 0, val_loss = 0, val_accuracy = 0, seconds = 0;
};

struct TrainResult {
  ModelFile model;          // the best epoch's weights, with full metadata
  double initial_loss = 0;  // on the first training batch, before any update
  std::vector<EpochRecord> epochs;
  int best_epoch = -1;
};

// The network's float parameters and buffers, by their libtorch names, into m->tensors.
void export_tensors(CmaNet& net, ModelFile* m);
// The reverse: m's tensors into net's parameters and buffers (same names and shapes, or
// std::invalid_argument naming the first that differs).
void import_tensors(const ModelFile& m, CmaNet& net);

TrainResult train_network(const NetConfig& net, const FeatureConfig& features,
                          const std::vector<Trial>& train, const std::vector<Trial>& val,
                          const TrainOptions& options);

}  // namespace cranio::perception::train
