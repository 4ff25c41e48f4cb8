#include "perception/cma_engine.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace cranio::perception {

using Eigen::MatrixXf;
using Eigen::VectorXf;
using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

struct Loader {
  const ModelFile& m;
  MatrixXf matrix(const std::string& name, int rows, int cols) const {
    const Tensor& t = m.get(name, {rows, cols});
    return Eigen::Map<const RowMajor>(t.data.data(), rows, cols);
  }
  VectorXf vector(const std::string& name, int n) const {
    const Tensor& t = m.get(name, {n});
    return Eigen::Map<const VectorXf>(t.data.data(), n);
  }
};

struct Linear {
  MatrixXf w;
  VectorXf b;
  void load(const Loader& l, const std::string& name, int in, int out) {
    w = l.matrix(name + ".weight", out, in);
    b = l.vector(name + ".bias", out);
  }
  // y = W x + b for every column of x (y may be a block of a preallocated matrix).
  template <typename In, typename Out>
  void apply(const In& x, Out&& y) const {
    y.noalias() = w * x;
    y.colwise() += b;
  }
};

struct LayerNorm {
  VectorXf gamma, beta;
  void load(const Loader& l, const std::string& name, int d) {
    gamma = l.vector(name + ".weight", d);
    beta = l.vector(name + ".bias", d);
  }
  template <typename M>
  void apply_columns(M&& x) const {
    for (Eigen::Index c = 0; c < x.cols(); ++c) {
      auto col = x.col(c);
      const float mean = col.mean();
      const float var = (col.array() - mean).square().mean();
      col = ((col.array() - mean) / std::sqrt(var + 1e-5f)).matrix().cwiseProduct(gamma) + beta;
    }
  }
};

// A causal 1-D convolution fed one column per cycle.
struct StreamConv {
  std::vector<MatrixXf> taps;  // kernel matrices [out × in], tap j at lag (k − 1 − j)·dilation
  VectorXf bias;
  MatrixXf history;  // in × span ring of past inputs
  int dilation = 1, pos = 0;
  void load(const Loader& l, const std::string& name, int in, int out, int kernel, int dil) {
    const Tensor& w = l.m.get(name + ".weight", {out, in, kernel});
    taps.assign(static_cast<size_t>(kernel), MatrixXf(out, in));
    for (int o = 0; o < out; ++o)
      for (int i = 0; i < in; ++i)
        for (int j = 0; j < kernel; ++j)
          taps[static_cast<size_t>(j)](o, i) =
              w.data[static_cast<size_t>((o * in + i) * kernel + j)];
    bias = l.vector(name + ".bias", out);
    dilation = dil;
    history = MatrixXf::Zero(in, (kernel - 1) * dil + 1);
  }
  void reset() {
    history.setZero();
    pos = 0;
  }
  template <typename In>
  void push(const In& x, VectorXf& y) {
    const int span = static_cast<int>(history.cols());
    pos = (pos + 1) % span;
    history.col(pos) = x;
    y = bias;
    const int k = static_cast<int>(taps.size());
    for (int j = 0; j < k; ++j) {
      const int lag = (k - 1 - j) * dilation;
      y.noalias() += taps[static_cast<size_t>(j)] * history.col((pos - lag + span) % span);
    }
  }
};

void relu(VectorXf& v) {
  v = v.cwiseMax(0.0f);
}

struct TcnBlock {
  StreamConv conv1, conv2;
  Linear downsample;
  bool has_downsample = false;
  VectorXf a, b, skip;
  void load(const Loader& l, const std::string& name, int in, int d, int kernel, int dil) {
    conv1.load(l, name + ".conv1.conv", in, d, kernel, dil);
    conv2.load(l, name + ".conv2.conv", d, d, kernel, dil);
    has_downsample = in != d;
    if (has_downsample) {
      const Tensor& w = l.m.get(name + ".downsample.weight", {d, in, 1});
      downsample.w = Eigen::Map<const RowMajor>(w.data.data(), d, in);
      downsample.b = l.vector(name + ".downsample.bias", d);
    }
    a.resize(d);
    b.resize(d);
    skip.resize(d);
  }
  void reset() {
    conv1.reset();
    conv2.reset();
  }
  template <typename In>
  void push(const In& x, VectorXf& out) {
    conv1.push(x, a);
    relu(a);
    conv2.push(a, b);
    relu(b);
    if (has_downsample) {
      skip.noalias() = downsample.w * x;
      skip += downsample.b;
      out = (b + skip).cwiseMax(0.0f);
    } else {
      out = (b + x).cwiseMax(0.0f);
    }
  }
};

struct AttentionBlock {
  Linear q, k, v, o, ff1, ff2;
  LayerNorm norm1, norm2;
  int heads = 1;
  MatrixXf Q, K, V, mixed, y, x, hidden, scores;
  void load(const Loader& l, const std::string& name, int d, int h, int ffn, int window) {
    q.load(l, name + ".q", d, d);
    k.load(l, name + ".k", d, d);
    v.load(l, name + ".v", d, d);
    o.load(l, name + ".o", d, d);
    ff1.load(l, name + ".ff1", d, ffn);
    ff2.load(l, name + ".ff2", ffn, d);
    norm1.load(l, name + ".norm1", d);
    norm2.load(l, name + ".norm2", d);
    heads = h;
    for (MatrixXf* m : {&Q, &K, &V, &mixed, &y, &x}) m->resize(d, window);
    hidden.resize(ffn, window);
    scores.resize(window, window);
  }
  // a attends over b (columns are frames); the outputs of the queries first_query … T − 1 are
  // left in x's first T − first_query columns. Attention is causal, so a query's output needs
  // only the keys up to it: computing a tail of queries gives those columns exactly.
  void run(const MatrixXf& a, const MatrixXf& b, Eigen::Index first_query = 0) {
    const Eigen::Index d = a.rows(), T = a.cols(), dh = d / heads, nq = T - first_query;
    q.apply(a.rightCols(nq), Q.leftCols(nq));
    k.apply(b, K);
    v.apply(b, V);
    const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
    for (int h = 0; h < heads; ++h) {
      // scores(j, c) = k_j · q_(first_query + c): column c holds that query's weights over the
      // keys j ≤ first_query + c.
      scores.leftCols(nq).noalias() =
          K.middleRows(h * dh, dh).transpose() * Q.middleRows(h * dh, dh).leftCols(nq);
      for (Eigen::Index c = 0; c < nq; ++c) {
        const Eigen::Index keys = first_query + c + 1;
        auto col = scores.col(c);
        auto live = col.head(keys).array();
        live *= scale;
        live = (live - live.maxCoeff()).exp();  // Eigen's vectorised exp
        live /= live.sum();
        col.tail(T - keys).setZero();
      }
      mixed.middleRows(h * dh, dh).leftCols(nq).noalias() =
          V.middleRows(h * dh, dh) * scores.leftCols(nq);
    }
    o.apply(mixed.leftCols(nq), y.leftCols(nq));
    x.leftCols(nq) = a.rightCols(nq) + y.leftCols(nq);
    norm1.apply_columns(x.leftCols(nq));
    ff1.apply(x.leftCols(nq), hidden.leftCols(nq));
    hidden.leftCols(nq) = hidden.leftCols(nq).cwiseMax(0.0f);
    ff2.apply(hidden.leftCols(nq), y.leftCols(nq));
    x.leftCols(nq) += y.leftCols(nq);
    norm2.apply_columns(x.leftCols(nq));
  }
};

// Appends a column to a d × T window (oldest first), dropping the oldest.
void shift_in(MatrixXf& window, const VectorXf& column) {
  const Eigen::Index d = window.rows(), T = window.cols();
  std::memmove(window.data(), window.data() + d, sizeof(float) * static_cast<size_t>(d * (T - 1)));
  window.col(T - 1) = column;
}

}  // namespace

struct CmaEngine::Impl {
  VectorXf mean, inv_std, frame;
  // Force
  std::vector<TcnBlock> tcn;
  VectorXf tcn_a, tcn_b;
  // Sound
  std::vector<StreamConv> sound_convs;
  Linear se1, se2;
  MatrixXf se_history;
  int se_pos = 0;
  VectorXf s_a, s_b, se_mean, se_hidden, se_gate;
  // Prior
  Linear mlp1, mlp2;
  StreamConv trend;
  VectorXf p_hidden, p_h, p_prev, p_both, p_trend;
  // Windows of branch outputs, and the attention stages
  MatrixXf win_f, win_s, win_p;
  AttentionBlock cross_fs, cross_sf, cross_fp;
  std::vector<AttentionBlock> encoder;
  Linear grn_fc1, grn_fc2, grn_gate, grn_skip;
  LayerNorm grn_norm;
  MatrixXf fused, g1, g2, g3, g_skip, seq, position;
  std::vector<MatrixXf> td_taps;
  VectorXf td_bias, bn_scale, bn_shift, td_out;
  Linear head1, head2;
  VectorXf h1, logits;
};

CmaEngine::CmaEngine(const ModelFile& model) : impl_(std::make_unique<Impl>()) {
  if (!model.meta.contains("net") || !model.meta.contains("features") ||
      !model.meta.contains("normalization"))
    throw ModelFileError("model metadata needs 'net', 'features' and 'normalization'");
  net_ = NetConfig::from_json(model.meta["net"]);
  features_ = FeatureConfig::from_json(model.meta["features"]);
  Impl& m = *impl_;
  const Loader l{model};
  const int d = net_.d_model, T = net_.window, dim = features_.frame_dim();
  const auto& norm = model.meta["normalization"];
  const auto mean = norm.at("mean").get<std::vector<float>>();
  const auto sd = norm.at("std").get<std::vector<float>>();
  if (static_cast<int>(mean.size()) != dim || static_cast<int>(sd.size()) != dim)
    throw ModelFileError("normalization has " + std::to_string(mean.size()) +
                         " entries, the feature frame has " + std::to_string(dim));
  m.mean = Eigen::Map<const VectorXf>(mean.data(), dim);
  m.inv_std = Eigen::Map<const VectorXf>(sd.data(), dim).cwiseMax(1e-6f).cwiseInverse();
  m.frame.resize(dim);
  if (net_.has_force()) {
    for (int i = 0; i < net_.tcn_levels; ++i) {
      m.tcn.emplace_back();
      m.tcn.back().load(l, "force_tcn.blocks." + std::to_string(i),
                        i == 0 ? features_.force_dim() : d, d, net_.tcn_kernel, 1 << i);
    }
    m.tcn_a.resize(d);
    m.tcn_b.resize(d);
  }
  if (net_.has_sound()) {
    for (int i = 0; i < net_.sound_layers; ++i) {
      m.sound_convs.emplace_back();
      m.sound_convs.back().load(l, "sound_branch.convs." + std::to_string(i) + ".conv",
                                i == 0 ? features_.sound_dim() : d, d, net_.sound_kernel, 1);
    }
    const int r = d / net_.se_reduction;
    m.se1.load(l, "sound_branch.se1", d, r);
    m.se2.load(l, "sound_branch.se2", r, d);
    m.se_history = MatrixXf::Zero(d, net_.se_window);
    m.s_a.resize(d);
    m.s_b.resize(d);
    m.se_mean.resize(d);
    m.se_hidden.resize(r);
    m.se_gate.resize(d);
  }
  m.mlp1.load(l, "prior_branch.mlp1", features_.prior_dim(), net_.prior_hidden);
  m.mlp2.load(l, "prior_branch.mlp2", net_.prior_hidden, d);
  m.trend.load(l, "prior_branch.trend.conv", 2 * d, d, net_.trend_kernel, 1);
  m.p_hidden.resize(net_.prior_hidden);
  m.p_h.resize(d);
  m.p_prev = VectorXf::Zero(d);
  m.p_both.resize(2 * d);
  m.p_trend.resize(d);
  m.win_f = MatrixXf::Zero(d, T);
  m.win_s = MatrixXf::Zero(d, T);
  m.win_p = MatrixXf::Zero(d, T);
  const bool fused = net_.modalities == Modalities::kFused;
  if (fused) {
    m.cross_fs.load(l, "cross_fs", d, net_.heads, net_.ffn, T);
    m.cross_sf.load(l, "cross_sf", d, net_.heads, net_.ffn, T);
  }
  m.cross_fp.load(l, "cross_fp", d, net_.heads, net_.ffn, T);
  const int width = (fused ? 3 : 2) * d;
  m.grn_fc1.load(l, "grn.fc1", width, d);
  m.grn_fc2.load(l, "grn.fc2", d, d);
  m.grn_gate.load(l, "grn.gate", d, 2 * d);
  m.grn_skip.load(l, "grn.skip", width, d);
  m.grn_norm.load(l, "grn.norm", d);
  m.fused.resize(width, T);
  m.g1.resize(d, T);
  m.g2.resize(d, T);
  m.g3.resize(2 * d, T);
  m.g_skip.resize(d, T);
  m.seq.resize(d, T);
  m.position = l.matrix("position", T, d).transpose();
  for (int i = 0; i < net_.transformer_layers; ++i) {
    m.encoder.emplace_back();
    m.encoder.back().load(l, "encoder." + std::to_string(i), d, net_.heads, net_.ffn, T);
  }
  {
    StreamConv td;  // only to unpack the taps
    td.load(l, "td.conv.conv", d, d, net_.td_kernel, 1);
    m.td_taps = td.taps;
    m.td_bias = td.bias;
    const VectorXf gamma = l.vector("td.bn.weight", d), beta = l.vector("td.bn.bias", d);
    const VectorXf rm = l.vector("td.bn.running_mean", d), rv = l.vector("td.bn.running_var", d);
    m.bn_scale = gamma.array() / (rv.array() + 1e-5f).sqrt();
    m.bn_shift = beta.array() - rm.array() * m.bn_scale.array();
    m.td_out.resize(d);
  }
  m.head1.load(l, "head1", d, d);
  m.head2.load(l, "head2", d, kNumStates);
  m.h1.resize(d);
  m.logits.resize(kNumStates);
  reset();
}

CmaEngine::~CmaEngine() = default;

void CmaEngine::reset() {
  Impl& m = *impl_;
  for (auto& b : m.tcn) b.reset();
  for (auto& c : m.sound_convs) c.reset();
  if (net_.has_sound()) m.se_history.setZero();
  m.se_pos = 0;
  m.trend.reset();
  m.p_prev.setZero();
  m.win_f.setZero();
  m.win_s.setZero();
  m.win_p.setZero();
  // The frames before the run: zero after normalisation, as in training.
  m.frame.setZero();
  for (int i = 0; i < net_.chunk() - 1; ++i) advance(m.frame.data());
}

void CmaEngine::advance(const float* z) {
  Impl& m = *impl_;
  const Eigen::Map<const VectorXf> frame(z, features_.frame_dim());
  const int fd = features_.force_dim(), sd = features_.sound_dim(), pd = features_.prior_dim();
  if (net_.has_force()) {
    VectorXf* in = nullptr;
    for (size_t i = 0; i < m.tcn.size(); ++i) {
      VectorXf& out = (i % 2 == 0) ? m.tcn_a : m.tcn_b;
      if (i == 0)
        m.tcn[i].push(frame.head(fd), out);
      else
        m.tcn[i].push(*in, out);
      in = &out;
    }
    shift_in(m.win_f, *in);
  }
  if (net_.has_sound()) {
    VectorXf* in = nullptr;
    for (size_t i = 0; i < m.sound_convs.size(); ++i) {
      VectorXf& out = (i % 2 == 0) ? m.s_a : m.s_b;
      if (i == 0)
        m.sound_convs[i].push(frame.segment(fd, sd), out);
      else
        m.sound_convs[i].push(*in, out);
      relu(out);
      in = &out;
    }
    m.se_pos = (m.se_pos + 1) % net_.se_window;
    m.se_history.col(m.se_pos) = *in;
    m.se_mean = m.se_history.rowwise().sum() / static_cast<float>(net_.se_window);
    m.se1.apply(m.se_mean, m.se_hidden);
    relu(m.se_hidden);
    m.se2.apply(m.se_hidden, m.se_gate);
    m.se_gate = (1.0f + (-m.se_gate.array()).exp()).inverse().matrix();
    m.se_mean = in->cwiseProduct(m.se_gate);  // reuse as the branch output
    shift_in(m.win_s, m.se_mean);
  }
  m.mlp1.apply(frame.segment(fd + sd, pd), m.p_hidden);
  relu(m.p_hidden);
  m.mlp2.apply(m.p_hidden, m.p_h);
  relu(m.p_h);
  const int d = net_.d_model;
  m.p_both.head(d) = m.p_h;
  m.p_both.tail(d) = m.p_h - m.p_prev;
  m.p_prev = m.p_h;
  m.trend.push(m.p_both, m.p_trend);
  m.p_trend = m.p_h + m.p_trend.cwiseMax(0.0f);
  shift_in(m.win_p, m.p_trend);
}

void CmaEngine::attend(double* posterior) {
  Impl& m = *impl_;
  const int d = net_.d_model, T = net_.window;
  if (net_.modalities == Modalities::kFused) {
    m.cross_fs.run(m.win_f, m.win_s);
    m.cross_sf.run(m.win_s, m.win_f);
    m.cross_fp.run(m.cross_fs.x, m.win_p);
    m.fused.topRows(d) = m.cross_fs.x;
    m.fused.middleRows(d, d) = m.cross_sf.x;
    m.fused.bottomRows(d) = m.cross_fp.x;
  } else {
    const MatrixXf& h = net_.has_force() ? m.win_f : m.win_s;
    m.cross_fp.run(h, m.win_p);
    m.fused.topRows(d) = h;
    m.fused.bottomRows(d) = m.cross_fp.x;
  }
  // Gated residual network.
  m.grn_fc1.apply(m.fused, m.g1);
  m.g1 = m.g1.unaryExpr([](float x) { return x > 0 ? x : std::expm1(x); });
  m.grn_fc2.apply(m.g1, m.g2);
  m.grn_gate.apply(m.g2, m.g3);
  m.grn_skip.apply(m.fused, m.g_skip);
  m.seq = m.g_skip.array() +
          m.g3.topRows(d).array() * (1.0f + (-m.g3.bottomRows(d).array()).exp()).inverse();
  m.grn_norm.apply_columns(m.seq);
  m.seq += m.position;
  // Eq. (4) below reads only the newest td_kernel frames: the last layer computes just those.
  const int k = net_.td_kernel;
  for (size_t i = 0; i < m.encoder.size(); ++i) {
    const Eigen::Index first = i + 1 == m.encoder.size() ? std::max(0, T - k) : 0;
    m.encoder[i].run(m.seq, m.seq, first);
    m.seq.rightCols(T - first) = m.encoder[i].x.leftCols(T - first);
  }
  // Eq. (4) at the last frame: causal taps over the newest td_kernel frames.
  m.td_out = m.td_bias;
  for (int j = 0; j < k; ++j) {
    const int col = T - 1 - (k - 1 - j);
    if (col >= 0) m.td_out.noalias() += m.td_taps[static_cast<size_t>(j)] * m.seq.col(col);
  }
  m.td_out = (m.td_out.cwiseProduct(m.bn_scale) + m.bn_shift).cwiseMax(0.0f) + m.seq.col(T - 1);
  m.head1.apply(m.td_out, m.h1);
  relu(m.h1);
  m.head2.apply(m.h1, m.logits);
  const float top = m.logits.maxCoeff();
  double sum = 0;
  for (int c = 0; c < kNumStates; ++c) {
    posterior[c] = std::exp(static_cast<double>(m.logits(c) - top));
    sum += posterior[c];
  }
  for (int c = 0; c < kNumStates; ++c) posterior[c] /= sum;
}

void CmaEngine::step(const float* raw_frame, double* posterior) {
  Impl& m = *impl_;
  const int dim = features_.frame_dim();
  for (int i = 0; i < dim; ++i) m.frame(i) = (raw_frame[i] - m.mean(i)) * m.inv_std(i);
  advance(m.frame.data());
  attend(posterior);
}

}  // namespace cranio::perception
