// A tiny training run on simulated plate trials: the loss falls, the best epoch is exported
// with full metadata, and the engine runs what was exported.
#include <gtest/gtest.h>

#include "perception/cma_engine.h"
#include "perception/train/trainer.h"
#include "perception_test_util.h"
#include "simulation/plate_trial.h"

namespace cranio::perception {
namespace {

std::vector<Trial> plates(uint64_t first_seed, int n, const FeatureConfig& f) {
  std::vector<Trial> trials;
  for (int i = 0; i < n; ++i) {
    simulation::PlateTrialParams p;
    p.seed = first_seed + static_cast<uint64_t>(i);
    p.feed_mm_s = 2.0;  // short trials
    trials.push_back(
        make_trial(simulation::simulate_plate_trial(p), f, "plate-" + std::to_string(p.seed)));
  }
  return trials;
}

// A few small batches on one thread, quietly: seconds, not minutes.
train::TrainOptions tiny(int epochs) {
  train::TrainOptions o;
  o.epochs = epochs;
  o.batch = 64;
  o.max_batches_per_epoch = 12;
  o.stride = 3;
  o.threads = 1;
  o.progress = false;
  o.seed = 4;
  return o;
}

TEST(Training, LossFallsAndTheExportRunsInTheEngine) {
  const FeatureConfig f;
  const auto train = plates(77000, 3, f), val = plates(77100, 1, f);
  NetConfig c = small_net(Modalities::kFused);
  train::TrainOptions o = tiny(3);
  o.patience = 5;
  const auto result = train::train_network(c, f, train, val, o);
  ASSERT_EQ(result.epochs.size(), 3u);
  EXPECT_LT(result.epochs.back().train_loss, 0.8 * result.initial_loss)
      << "initial " << result.initial_loss << ", last epoch " << result.epochs.back().train_loss;
  EXPECT_GE(result.best_epoch, 1);
  const auto& meta = result.model.meta;
  for (const char* key :
       {"net", "features", "normalization", "classes", "training", "class_weights"})
    EXPECT_TRUE(meta.contains(key)) << key;
  EXPECT_EQ(meta["classes"].size(), 5u);
  const auto path = std::filesystem::temp_directory_path() / "cranio-tiny.cpm";
  write_model(path, result.model);
  CmaEngine engine(read_model(path));
  std::filesystem::remove(path);
  double o_t[kNumStates];
  for (size_t k = 0; k < val[0].cycles(); ++k) engine.step(val[0].frame(k), o_t);
  double sum = 0;
  for (double x : o_t) sum += x;
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

TEST(Training, SameSeedSameWeights) {
  const FeatureConfig f;
  const auto train = plates(77200, 2, f), val = plates(77300, 1, f);
  NetConfig c = small_net(Modalities::kForce);
  train::TrainOptions o;
  o.epochs = 1;
  o.batch = 32;
  o.max_batches_per_epoch = 4;
  o.threads = 1;
  o.progress = false;
  const auto a = train::train_network(c, f, train, val, o),
             b = train::train_network(c, f, train, val, o);
  EXPECT_EQ(a.model.tensors.at("head2.weight").data, b.model.tensors.at("head2.weight").data);
}

TEST(Training, AWarmStartBeginsWhereTheInitialModelEndedAndKeepsItsNormalisation) {
  // A DAgger round (tools/dagger.sh) retrains from the last model on more data: its first loss
  // is the initial model's, not a fresh network's, and its inputs are scaled as before.
  const FeatureConfig f;
  const auto train = plates(77000, 3, f), val = plates(77100, 1, f);
  const NetConfig c = small_net(Modalities::kFused);
  train::TrainOptions o = tiny(2);
  const auto first = train::train_network(c, f, train, val, o);
  const auto more = plates(77200, 2, f);
  o.init = &first.model;
  o.epochs = 1;
  const auto warm = train::train_network(c, f, more, val, o);
  EXPECT_EQ(warm.model.meta["normalization"], first.model.meta["normalization"]);
  EXPECT_LT(warm.initial_loss, 0.8 * first.initial_loss)
      << "warm " << warm.initial_loss << ", fresh " << first.initial_loss;
  // Another network's weights do not fit: refused with a reason.
  NetConfig other = c;
  other.d_model *= 2;
  EXPECT_THROW(train::train_network(other, f, more, val, o), std::invalid_argument);
}

}  // namespace
}  // namespace cranio::perception
