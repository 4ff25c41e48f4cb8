// Algorithm 1 of the paper: the adaptive Bayesian filter over the network's posterior O_t.
// A one-way Markov chain (A), an observation smoothed with α_st, or α_tr when a breakthrough
// is suggested from the inner cortical state (τ), context gating that moves evidence of the
// inner layers back to the upper ones while the belief is still there (λ_pen, w), a boost of
// the breakthrough likelihood from the inner cortex (λ_bst), ε against underflow, and a lock
// once breakthrough is the estimate. step() is allocation-free.
#pragma once

#include <array>
#include <nlohmann/json.hpp>

#include "perception/net_config.h"

namespace cranio::perception {

using Belief = std::array<double, kNumStates>;

struct AbfParams {
  // Row-stochastic, upper bidiagonal: stay or move one layer deeper; breakthrough absorbs.
  std::array<Belief, kNumStates> A = {{{0.90, 0.10, 0, 0, 0},
                                       {0, 0.95, 0.05, 0, 0},
                                       {0, 0, 0.95, 0.05, 0},
                                       {0, 0, 0, 0.90, 0.10},
                                       {0, 0, 0, 0, 1}}};
  double tau = 0.5;         // O_t[break] above this, from the inner cortex, switches to α_tr
  double alpha_st = 0.5;    // observation smoothing in steady state
  double alpha_tr = 0.9;    // … and in a suspected transition (follows the new evidence fast)
  double lambda_pen = 0.2;  // evidence kept for the inner layers while the belief is above them
  double lambda_bst = 1.5;  // breakthrough likelihood boost from the inner cortex
  std::array<double, 2> w = {0.5, 0.5};  // where the removed evidence goes: Cort1, Canc
  double epsilon = 1e-6;
  Belief b0 = {1, 0, 0, 0, 0};  // the run starts in air

  nlohmann::json to_json() const;
  // Starts from `base` and overrides the keys present; throws std::invalid_argument naming the
  // bad key (A rows must be stochastic and never go back a layer).
  static AbfParams from_json(const nlohmann::json& j, const AbfParams& base);
  static AbfParams from_json(const nlohmann::json& j) { return from_json(j, AbfParams{}); }
};

class AdaptiveBayesianFilter {
 public:
  explicit AdaptiveBayesianFilter(const AbfParams& params = {});
  void reset();
  // Releases a breakthrough lock the executor refused (declared before the bone could be
  // through): the filter goes on from the diploë, belief and smoothed evidence alike, so a new
  // lock needs fresh evidence through the inner table — not the evidence that made the old one.
  void rearm();
  // One cycle: O_t in, s_t out; belief() and smoothed() hold b_t and Ō_t afterwards.
  int step(const Belief& observation);

  const Belief& belief() const { return b_; }
  const Belief& smoothed() const { return o_bar_; }
  bool locked() const { return locked_; }
  const AbfParams& params() const { return p_; }

 private:
  AbfParams p_;
  Belief b_{}, o_bar_{};
  bool locked_ = false;
};

int argmax(const Belief& b);

}  // namespace cranio::perception
