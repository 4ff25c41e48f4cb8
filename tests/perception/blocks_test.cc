// Shape and causality of every block of the network: perturbing frame j never changes an
// output before j (and does change the output at j). Eval mode: in training BatchNorm pools
// statistics over batch and time, at inference it uses its running statistics.
#include <gtest/gtest.h>

#include <functional>

#include "perception/train/cma_net.h"
#include "perception_test_util.h"

namespace cranio::perception::train {
namespace {

using Block = std::function<torch::Tensor(const torch::Tensor&)>;

// x: [B, T, C] → y: [B, T, out]
void expect_causal(const Block& block, int64_t channels, int64_t out_channels, const char* name) {
  torch::NoGradGuard g;
  const int64_t T = 20, j = 13;
  auto x = torch::randn({2, T, channels});
  const auto y = block(x);
  ASSERT_EQ(y.sizes(), (std::vector<int64_t>{2, T, out_channels})) << name;
  auto x2 = x.clone();
  x2.select(1, j).add_(torch::randn({2, channels}) * 3);
  const auto y2 = block(x2);
  EXPECT_TRUE(torch::equal(y.narrow(1, 0, j), y2.narrow(1, 0, j))) << name << ": the past changed";
  EXPECT_GT((y.select(1, j) - y2.select(1, j)).abs().max().item<float>(), 1e-6)
      << name << ": the present did not change";
}

TEST(Blocks, EveryBlockIsCausalAndKeepsItsShape) {
  torch::manual_seed(5);
  NetConfig c = small_net(Modalities::kFused);
  const int d = c.d_model;
  CausalConv conv(7, d, 3, 2);
  expect_causal([&](const torch::Tensor& x) { return conv(x.transpose(1, 2)).transpose(1, 2); }, 7,
                d, "causal conv");
  ResidualBlock res(7, d, 3, 4, 0);
  expect_causal([&](const torch::Tensor& x) { return res(x.transpose(1, 2)).transpose(1, 2); }, 7,
                d, "residual block");
  ForceTcn tcn(9, c);
  expect_causal([&](const torch::Tensor& x) { return tcn(x); }, 9, d, "force TCN");
  SoundBranch sound(25, c);
  expect_causal([&](const torch::Tensor& x) { return sound(x); }, 25, d, "sound conv + SE");
  PriorBranch prior(2, c);
  expect_causal([&](const torch::Tensor& x) { return prior(x); }, 2, d, "prior MLP + trend conv");
  AttentionBlock attention(d, c.heads, c.ffn, 0);
  attention->eval();
  expect_causal([&](const torch::Tensor& x) { return attention(x, x); }, d, d,
                "self-attention block");
  const auto other = torch::randn({2, 20, d});
  expect_causal([&](const torch::Tensor& x) { return attention(x, other); }, d, d,
                "cross-attention (query side)");
  expect_causal([&](const torch::Tensor& x) { return attention(other, x); }, d, d,
                "cross-attention (key side)");
  Grn grn(3 * d, d, 0);
  expect_causal([&](const torch::Tensor& x) { return grn(x); }, 3 * d, d, "gated residual network");
  TemporalDifference td(d, c.td_kernel);
  td->eval();
  expect_causal([&](const torch::Tensor& x) { return td(x); }, d, d, "temporal-difference conv");
}

TEST(Blocks, TheNetworkGivesOneRowOfLogitsPerChunkForEachVariant) {
  torch::manual_seed(6);
  FeatureConfig f;
  for (Modalities m : {Modalities::kFused, Modalities::kForce, Modalities::kSound}) {
    NetConfig c = small_net(m);
    CmaNet net(c, f.force_dim(), f.sound_dim(), f.prior_dim());
    net->eval();
    torch::NoGradGuard g;
    const auto logits = net(torch::randn({3, c.chunk(), f.force_dim()}),
                            torch::randn({3, c.chunk(), f.sound_dim()}),
                            torch::randn({3, c.chunk(), f.prior_dim()}));
    EXPECT_EQ(logits.sizes(), (std::vector<int64_t>{3, kNumStates})) << to_string(m);
    // A single-modality network has no weights for the other one.
    bool has_sound = false, has_force = false;
    for (const auto& p : net->named_parameters()) {
      has_sound |= p.key().rfind("sound_branch", 0) == 0;
      has_force |= p.key().rfind("force_tcn", 0) == 0;
    }
    EXPECT_EQ(has_force, m != Modalities::kSound);
    EXPECT_EQ(has_sound, m != Modalities::kForce);
  }
}

TEST(Blocks, HistoryCoversEveryBranchsReceptiveField) {
  // The chunk's first window frame must not depend on the zero padding before the chunk:
  // perturbing frame 0 of a chunk leaves the output of a chunk one frame longer unchanged.
  torch::manual_seed(8);
  FeatureConfig f;
  NetConfig c = small_net(Modalities::kFused);
  CmaNet net(c, f.force_dim(), f.sound_dim(), f.prior_dim());
  net->eval();
  torch::NoGradGuard g;
  EXPECT_EQ(c.history(), 4 * (1 + 2));  // two TCN levels of kernel 3: 2·2·(1 + 2)
  const int64_t L = c.chunk();
  auto force = torch::randn({1, L + 1, f.force_dim()}),
       sound = torch::randn({1, L + 1, f.sound_dim()}),
       prior = torch::randn({1, L + 1, f.prior_dim()});
  const auto a = net(force, sound, prior);
  const auto b = net(force.narrow(1, 1, L), sound.narrow(1, 1, L), prior.narrow(1, 1, L));
  EXPECT_LT((a - b).abs().max().item<float>(), 1e-5);
}

}  // namespace
}  // namespace cranio::perception::train
