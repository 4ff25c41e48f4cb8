#include "perception/train/cma_net.h"

#include <cmath>

namespace cranio::perception::train {

namespace F = torch::nn::functional;

CausalConvImpl::CausalConvImpl(int in, int out, int kernel, int dilation)
    : pad((kernel - 1) * dilation) {
  conv = register_module(
      "conv", torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, kernel).dilation(dilation)));
}

torch::Tensor CausalConvImpl::forward(const torch::Tensor& x) {
  return conv(pad ? F::pad(x, F::PadFuncOptions({pad, 0})) : x);
}

ResidualBlockImpl::ResidualBlockImpl(int in, int out, int kernel, int dilation, double dropout) {
  conv1 = register_module("conv1", CausalConv(in, out, kernel, dilation));
  conv2 = register_module("conv2", CausalConv(out, out, kernel, dilation));
  if (in != out)
    downsample =
        register_module("downsample", torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, 1)));
  drop = register_module("drop", torch::nn::Dropout(dropout));
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x) {
  auto y = drop(torch::relu(conv1(x)));
  y = drop(torch::relu(conv2(y)));
  return torch::relu(y + (downsample ? downsample(x) : x));
}

ForceTcnImpl::ForceTcnImpl(int in, const NetConfig& c) {
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < c.tcn_levels; ++i)
    blocks->push_back(
        ResidualBlock(i == 0 ? in : c.d_model, c.d_model, c.tcn_kernel, 1 << i, c.dropout));
}

torch::Tensor ForceTcnImpl::forward(const torch::Tensor& x) {
  auto y = x.transpose(1, 2);
  for (auto& b : *blocks) y = b->as<ResidualBlock>()->forward(y);
  return y.transpose(1, 2);
}

SoundBranchImpl::SoundBranchImpl(int in, const NetConfig& c) : se_window(c.se_window) {
  convs = register_module("convs", torch::nn::ModuleList());
  for (int i = 0; i < c.sound_layers; ++i)
    convs->push_back(CausalConv(i == 0 ? in : c.d_model, c.d_model, c.sound_kernel, 1));
  se1 = register_module("se1", torch::nn::Linear(c.d_model, c.d_model / c.se_reduction));
  se2 = register_module("se2", torch::nn::Linear(c.d_model / c.se_reduction, c.d_model));
}

torch::Tensor SoundBranchImpl::forward(const torch::Tensor& x) {
  auto y = x.transpose(1, 2);
  for (auto& conv : *convs) y = torch::relu(conv->as<CausalConv>()->forward(y));
  // Squeeze over the recent past only, so the gate never looks ahead.
  auto squeezed = F::avg_pool1d(F::pad(y, F::PadFuncOptions({se_window - 1, 0})),
                                F::AvgPool1dFuncOptions(se_window).stride(1));
  auto gate = torch::sigmoid(se2(torch::relu(se1(squeezed.transpose(1, 2)))));
  return y.transpose(1, 2) * gate;
}

PriorBranchImpl::PriorBranchImpl(int in, const NetConfig& c) {
  mlp1 = register_module("mlp1", torch::nn::Linear(in, c.prior_hidden));
  mlp2 = register_module("mlp2", torch::nn::Linear(c.prior_hidden, c.d_model));
  trend = register_module("trend", CausalConv(2 * c.d_model, c.d_model, c.trend_kernel, 1));
}

torch::Tensor PriorBranchImpl::forward(const torch::Tensor& x) {
  auto h = torch::relu(mlp2(torch::relu(mlp1(x))));  // [B, T, d]
  auto previous = F::pad(h.transpose(1, 2), F::PadFuncOptions({1, 0})).narrow(2, 0, h.size(1));
  auto both = torch::cat({h.transpose(1, 2), h.transpose(1, 2) - previous}, 1);
  return h + torch::relu(trend(both)).transpose(1, 2);
}

AttentionBlockImpl::AttentionBlockImpl(int d, int heads_, int ffn, double dropout) : heads(heads_) {
  q = register_module("q", torch::nn::Linear(d, d));
  k = register_module("k", torch::nn::Linear(d, d));
  v = register_module("v", torch::nn::Linear(d, d));
  o = register_module("o", torch::nn::Linear(d, d));
  ff1 = register_module("ff1", torch::nn::Linear(d, ffn));
  ff2 = register_module("ff2", torch::nn::Linear(ffn, d));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  drop = register_module("drop", torch::nn::Dropout(dropout));
}

torch::Tensor AttentionBlockImpl::forward(const torch::Tensor& a, const torch::Tensor& b) {
  const int64_t B = a.size(0), T = a.size(1), d = a.size(2), dh = d / heads;
  auto split = [&](const torch::Tensor& x) { return x.view({B, T, heads, dh}).transpose(1, 2); };
  auto scores = torch::matmul(split(q(a)), split(k(b)).transpose(-2, -1)) / std::sqrt(double(dh));
  auto weights = drop(torch::softmax(scores + causal_mask(T).to(a.device()), -1));
  auto mixed = torch::matmul(weights, split(v(b))).transpose(1, 2).reshape({B, T, d});
  auto x = norm1(a + drop(o(mixed)));
  return norm2(x + drop(ff2(torch::relu(ff1(x)))));
}

GrnImpl::GrnImpl(int in, int d, double dropout) {
  fc1 = register_module("fc1", torch::nn::Linear(in, d));
  fc2 = register_module("fc2", torch::nn::Linear(d, d));
  gate = register_module("gate", torch::nn::Linear(d, 2 * d));
  skip = register_module("skip", torch::nn::Linear(in, d));
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  drop = register_module("drop", torch::nn::Dropout(dropout));
}

torch::Tensor GrnImpl::forward(const torch::Tensor& x) {
  auto h = drop(fc2(F::elu(fc1(x))));
  return norm(skip(x) + F::glu(gate(h), F::GLUFuncOptions(-1)));
}

TemporalDifferenceImpl::TemporalDifferenceImpl(int d, int kernel) {
  conv = register_module("conv", CausalConv(d, d, kernel, 1));
  bn = register_module("bn", torch::nn::BatchNorm1d(d));
}

torch::Tensor TemporalDifferenceImpl::forward(const torch::Tensor& h) {
  return h + torch::relu(bn(conv(h.transpose(1, 2)))).transpose(1, 2);
}

CmaNetImpl::CmaNetImpl(const NetConfig& c, int force_dim, int sound_dim, int prior_dim)
    : config(c) {
  const int d = c.d_model;
  if (c.has_force()) force_tcn = register_module("force_tcn", ForceTcn(force_dim, c));
  if (c.has_sound()) sound_branch = register_module("sound_branch", SoundBranch(sound_dim, c));
  prior_branch = register_module("prior_branch", PriorBranch(prior_dim, c));
  if (c.modalities == Modalities::kFused) {
    cross_fs = register_module("cross_fs", AttentionBlock(d, c.heads, c.ffn, c.dropout));
    cross_sf = register_module("cross_sf", AttentionBlock(d, c.heads, c.ffn, c.dropout));
  }
  cross_fp = register_module("cross_fp", AttentionBlock(d, c.heads, c.ffn, c.dropout));
  const int fused_width = (c.modalities == Modalities::kFused ? 3 : 2) * d;
  grn = register_module("grn", Grn(fused_width, d, c.dropout));
  position = register_parameter("position", 0.02 * torch::randn({c.window, d}));
  encoder = register_module("encoder", torch::nn::ModuleList());
  for (int i = 0; i < c.transformer_layers; ++i)
    encoder->push_back(AttentionBlock(d, c.heads, c.ffn, c.dropout));
  td = register_module("td", TemporalDifference(d, c.td_kernel));
  head1 = register_module("head1", torch::nn::Linear(d, d));
  head2 = register_module("head2", torch::nn::Linear(d, kNumStates));
}

torch::Tensor CmaNetImpl::forward(const torch::Tensor& force, const torch::Tensor& sound,
                                  const torch::Tensor& prior) {
  const int64_t w = config.window, start = force.size(1) - w;
  auto last = [&](const torch::Tensor& x) { return x.narrow(1, start, w); };
  const auto hp = last(prior_branch(prior));
  torch::Tensor fused;
  if (config.modalities == Modalities::kFused) {
    const auto hf = last(force_tcn(force)), hs = last(sound_branch(sound));
    // Stage 1: force and sound attend to each other; stage 2: force to the progress prior.
    const auto f_s = cross_fs(hf, hs), s_f = cross_sf(hs, hf);
    fused = torch::cat({f_s, s_f, cross_fp(f_s, hp)}, -1);
  } else {
    const auto h = config.has_force() ? last(force_tcn(force)) : last(sound_branch(sound));
    fused = torch::cat({h, cross_fp(h, hp)}, -1);
  }
  auto x = grn(fused) + position;
  for (auto& layer : *encoder) {
    auto* block = layer->as<AttentionBlock>();
    x = block->forward(x, x);
  }
  x = td(x);
  return head2(torch::relu(head1(x.select(1, w - 1))));
}

torch::Tensor causal_mask(int64_t t) {
  return torch::full({t, t}, -std::numeric_limits<float>::infinity()).triu(1);
}

}  // namespace cranio::perception::train
