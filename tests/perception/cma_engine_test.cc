// The Eigen engine that runs in the control cycle computes what the libtorch network trained:
// for every cycle of a random stream, the streamed posterior equals the network's output on
// the chunk ending at that cycle (frames before the start are zero), for all three variants.
#include "perception/cma_engine.h"

#include <gtest/gtest.h>

#include <random>

#include "perception/train/cma_net.h"
#include "perception_test_util.h"

namespace cranio::perception {
namespace {

void expect_engine_matches_network(const NetConfig& c) {
  torch::manual_seed(3);
  FeatureConfig f;
  train::CmaNet net(c, f.force_dim(), f.sound_dim(), f.prior_dim());
  randomize_batchnorm(net);
  net->eval();
  const ModelFile model = export_for_test(net, c, f);
  CmaEngine engine(model);

  const int dim = f.frame_dim(), cycles = c.chunk() + 25;
  std::mt19937 rng(11);
  std::normal_distribution<float> normal(0, 1);
  std::vector<float> raw(static_cast<size_t>(cycles * dim));
  for (auto& x : raw) x = normal(rng);
  // With mean 0 and std 1 in the model, raw frames are already normalised.
  auto padded = torch::zeros({c.chunk() - 1 + cycles, dim});
  padded.narrow(0, c.chunk() - 1, cycles).copy_(torch::from_blob(raw.data(), {cycles, dim}));
  torch::NoGradGuard no_grad;
  double worst = 0, lo = 1, hi = 0;
  for (int k = 0; k < cycles; ++k) {
    double posterior[kNumStates];
    engine.step(raw.data() + k * dim, posterior);
    const auto x = padded.narrow(0, k, c.chunk()).unsqueeze(0);
    const auto expected =
        torch::softmax(net(x.narrow(2, 0, f.force_dim()), x.narrow(2, f.force_dim(), f.sound_dim()),
                           x.narrow(2, f.force_dim() + f.sound_dim(), f.prior_dim())),
                       1);
    for (int s = 0; s < kNumStates; ++s) {
      worst = std::max(worst, std::abs(posterior[s] - expected[0][s].item<double>()));
      lo = std::min(lo, posterior[s]);
      hi = std::max(hi, posterior[s]);
    }
  }
  // The comparison means something only if the outputs move.
  EXPECT_GT(hi - lo, 0.05);
  EXPECT_LT(worst, 2e-5) << "largest posterior difference over " << cycles << " cycles";
  // reset() starts the same stream again, bit for bit.
  engine.reset();
  double first[kNumStates], again[kNumStates];
  CmaEngine fresh(model);
  fresh.step(raw.data(), first);
  engine.step(raw.data(), again);
  for (int s = 0; s < kNumStates; ++s) EXPECT_EQ(first[s], again[s]);
}

class EngineMatchesNetwork : public ::testing::TestWithParam<Modalities> {};

TEST_P(EngineMatchesNetwork, OnEveryCycleOfAStream) {
  expect_engine_matches_network(small_net(GetParam()));
}

// Only the last encoder layer computes a tail of queries; the ones before it feed it the whole
// window, which this checks.
TEST(EngineMatchesNetworkWithTwoEncoderLayers, OnEveryCycleOfAStream) {
  NetConfig c = small_net(Modalities::kFused);
  c.transformer_layers = 2;
  c.td_kernel = 4;
  expect_engine_matches_network(c);
}

INSTANTIATE_TEST_SUITE_P(Variants, EngineMatchesNetwork,
                         ::testing::Values(Modalities::kFused, Modalities::kForce,
                                           Modalities::kSound),
                         [](const auto& p) { return to_string(p.param); });

TEST(CmaEngine, RefusesAModelWhoseTensorsDoNotFitItsConfiguration) {
  torch::manual_seed(1);
  NetConfig c = small_net(Modalities::kFused);
  FeatureConfig f;
  train::CmaNet net(c, f.force_dim(), f.sound_dim(), f.prior_dim());
  ModelFile model = export_for_test(net, c, f);
  model.meta["net"]["d_model"] = 24;
  try {
    CmaEngine engine(model);
    FAIL() << "accepted a model with the wrong width";
  } catch (const ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("force_tcn.blocks.0.conv1.conv.weight"), std::string::npos)
        << e.what();
  }
  model = export_for_test(net, c, f);
  model.tensors.erase("head2.bias");
  EXPECT_THROW(CmaEngine{model}, ModelFileError);
}

}  // namespace
}  // namespace cranio::perception
