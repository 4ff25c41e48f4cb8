// The CMA-TCN-Transformer of paper §IV-B in libtorch, for training. Inference in the control
// cycle runs the same weights in perception/cma_engine.h (no libtorch, no allocation); the two
// are checked against each other in tests/unit/cma_engine_test.cc.
//
// Input: three [B, chunk, dim] tensors (force, sound, prior features, normalised), where
// chunk = window + history: the convolutional branches run over the whole chunk, the
// attention stages over its last `window` frames. Output: logits [B, 5] of the last frame.
#pragma once

#include <torch/torch.h>

#include "perception/net_config.h"

namespace cranio::perception::train {

// A 1-D convolution that sees only the present and the past (left padding).
struct CausalConvImpl : torch::nn::Module {
  CausalConvImpl(int in, int out, int kernel, int dilation);
  torch::Tensor forward(const torch::Tensor& x);  // [B, C, T] → [B, out, T]
  torch::nn::Conv1d conv{nullptr};
  int pad;
};
TORCH_MODULE(CausalConv);

// Fig. CMA_blocks(a): two dilated causal convolutions with a residual connection.
struct ResidualBlockImpl : torch::nn::Module {
  ResidualBlockImpl(int in, int out, int kernel, int dilation, double dropout);
  torch::Tensor forward(const torch::Tensor& x);  // [B, C, T]
  CausalConv conv1{nullptr}, conv2{nullptr};
  torch::nn::Conv1d downsample{nullptr};  // 1×1 when the widths differ
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(ResidualBlock);

struct ForceTcnImpl : torch::nn::Module {
  ForceTcnImpl(int in, const NetConfig& c);
  torch::Tensor forward(const torch::Tensor& x);  // [B, T, in] → [B, T, d]
  torch::nn::ModuleList blocks;
};
TORCH_MODULE(ForceTcn);

// Fig. CMA_blocks(b): causal squeeze (mean over the last se_window frames) and excitation.
struct SoundBranchImpl : torch::nn::Module {
  SoundBranchImpl(int in, const NetConfig& c);
  torch::Tensor forward(const torch::Tensor& x);  // [B, T, in] → [B, T, d]
  torch::nn::ModuleList convs;
  torch::nn::Linear se1{nullptr}, se2{nullptr};
  int se_window;
};
TORCH_MODULE(SoundBranch);

// The prior branch: an MLP per frame, then Fig. CMA_blocks(c), a causal convolution over the
// features and their first difference (the trend), added back.
struct PriorBranchImpl : torch::nn::Module {
  PriorBranchImpl(int in, const NetConfig& c);
  torch::Tensor forward(const torch::Tensor& x);  // [B, T, in] → [B, T, d]
  torch::nn::Linear mlp1{nullptr}, mlp2{nullptr};
  CausalConv trend{nullptr};
};
TORCH_MODULE(PriorBranch);

// Fig. CMA_blocks(d)/(e): multi-head attention of a over b (a == b: self-attention) with a
// causal mask, residual + LayerNorm, feed-forward, residual + LayerNorm.
struct AttentionBlockImpl : torch::nn::Module {
  AttentionBlockImpl(int d, int heads, int ffn, double dropout);
  torch::Tensor forward(const torch::Tensor& a, const torch::Tensor& b);  // [B, T, d]
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, o{nullptr}, ff1{nullptr}, ff2{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Dropout drop{nullptr};
  int heads;
};
TORCH_MODULE(AttentionBlock);

// Gated residual network: LN(skip(x) + GLU(fc2(ELU(fc1(x))))).
struct GrnImpl : torch::nn::Module {
  GrnImpl(int in, int d, double dropout);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr}, gate{nullptr}, skip{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(Grn);

// Eq. (4): H + ReLU(BN(Conv(H^T)))^T, a high-pass boost after the Transformer.
struct TemporalDifferenceImpl : torch::nn::Module {
  TemporalDifferenceImpl(int d, int kernel);
  torch::Tensor forward(const torch::Tensor& h);  // [B, T, d]
  CausalConv conv{nullptr};
  torch::nn::BatchNorm1d bn{nullptr};
};
TORCH_MODULE(TemporalDifference);

struct CmaNetImpl : torch::nn::Module {
  CmaNetImpl(const NetConfig& c, int force_dim, int sound_dim, int prior_dim);
  torch::Tensor forward(const torch::Tensor& force, const torch::Tensor& sound,
                        const torch::Tensor& prior);  // → logits [B, 5]
  NetConfig config;
  ForceTcn force_tcn{nullptr};
  SoundBranch sound_branch{nullptr};
  PriorBranch prior_branch{nullptr};
  AttentionBlock cross_fs{nullptr}, cross_sf{nullptr}, cross_fp{nullptr};
  Grn grn{nullptr};
  torch::Tensor position;  // learned positional embedding [window, d]
  torch::nn::ModuleList encoder;
  TemporalDifference td{nullptr};
  torch::nn::Linear head1{nullptr}, head2{nullptr};
};
TORCH_MODULE(CmaNet);

// Additive causal mask [T, T]: 0 on and below the diagonal, −inf above.
torch::Tensor causal_mask(int64_t t);

}  // namespace cranio::perception::train
