#include "perception/abf.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace cranio::perception {

int argmax(const Belief& b) {
  int best = 0;
  for (int i = 1; i < kNumStates; ++i)
    if (b[static_cast<size_t>(i)] > b[static_cast<size_t>(best)]) best = i;
  return best;
}

nlohmann::json AbfParams::to_json() const {
  return {{"A", A},
          {"tau", tau},
          {"alpha_st", alpha_st},
          {"alpha_tr", alpha_tr},
          {"lambda_pen", lambda_pen},
          {"lambda_bst", lambda_bst},
          {"w", w},
          {"epsilon", epsilon},
          {"b0", b0}};
}

AbfParams AbfParams::from_json(const nlohmann::json& j, const AbfParams& base) {
  if (!j.is_object()) throw std::invalid_argument("abf settings must be a JSON object");
  AbfParams p = base;
  auto number = [&](const std::string& key, double& v, double lo, double hi) {
    const auto& x = j[key];
    if (!x.is_number() || x.get<double>() < lo || x.get<double>() > hi)
      throw std::invalid_argument("abf." + key + " must be a number in [" + std::to_string(lo) +
                                  ", " + std::to_string(hi) + "]");
    v = x.get<double>();
  };
  for (const auto& [key, value] : j.items()) {
    try {
      if (key == "tau")
        number(key, p.tau, 0, 1);
      else if (key == "alpha_st")
        number(key, p.alpha_st, 0, 1);
      else if (key == "alpha_tr")
        number(key, p.alpha_tr, 0, 1);
      else if (key == "lambda_pen")
        number(key, p.lambda_pen, 0, 1);
      else if (key == "lambda_bst")
        number(key, p.lambda_bst, 0, 100);
      else if (key == "epsilon")
        number(key, p.epsilon, 0, 1);
      else if (key == "w")
        p.w = value.get<std::array<double, 2>>();
      else if (key == "b0")
        p.b0 = value.get<Belief>();
      else if (key == "A")
        p.A = value.get<std::array<Belief, kNumStates>>();
      else
        throw std::invalid_argument("abf." + key + " is not a filter setting");
    } catch (const nlohmann::json::exception&) {
      throw std::invalid_argument("abf." + key + " has the wrong shape or type");
    }
  }
  for (int i = 0; i < kNumStates; ++i) {
    double sum = 0;
    for (int k = 0; k < kNumStates; ++k) {
      const double a = p.A[static_cast<size_t>(i)][static_cast<size_t>(k)];
      if (a < 0)
        throw std::invalid_argument("abf.A has a negative entry in row " + std::to_string(i));
      if (k < i && a > 0)
        throw std::invalid_argument("abf.A row " + std::to_string(i) +
                                    " goes back a layer: bone-layer progression is one-way");
      // One layer at a time: a re-armed filter (diploë) cannot lock on its next cycle.
      if (k > i + 1 && a > 0)
        throw std::invalid_argument("abf.A row " + std::to_string(i) +
                                    " skips a layer: the chain moves one layer deeper at most");
      sum += a;
    }
    if (std::abs(sum - 1) > 1e-6)
      throw std::invalid_argument("abf.A row " + std::to_string(i) + " sums to " +
                                  std::to_string(sum) + ", not 1");
  }
  return p;
}

AdaptiveBayesianFilter::AdaptiveBayesianFilter(const AbfParams& params) : p_(params) {
  reset();
}

void AdaptiveBayesianFilter::reset() {
  b_ = p_.b0;
  o_bar_ = p_.b0;  // Ō_0: no observation yet, so the smoothed one starts where the belief does
  locked_ = false;
}

void AdaptiveBayesianFilter::rearm() {
  b_ = {0, 0, 1, 0, 0};
  o_bar_ = b_;
  locked_ = false;
}

int AdaptiveBayesianFilter::step(const Belief& o) {
  if (locked_) return kBreak;  // b stays e_5 and Ō stays as it was
  const int s_prev = argmax(b_);
  const double alpha = (s_prev == kCort2 && o[kBreak] > p_.tau) ? p_.alpha_tr : p_.alpha_st;
  Belief L;
  for (size_t i = 0; i < kNumStates; ++i) L[i] = alpha * o[i] + (1 - alpha) * o_bar_[i];
  o_bar_ = L;
  // Context gating: above the inner cortex, evidence for the deep layers is mostly noise.
  if (s_prev == kAir || s_prev == kCort1 || s_prev == kCanc) {
    const double delta = L[kCort2] * (1 - p_.lambda_pen);
    L[kCort1] += p_.w[0] * delta;
    L[kCanc] += p_.w[1] * delta;
    L[kCort2] *= p_.lambda_pen;
    L[kBreak] *= p_.lambda_pen;
  } else if (s_prev == kCort2) {
    L[kBreak] *= p_.lambda_bst;
  }
  Belief post{};
  double norm = 0;
  for (size_t k = 0; k < kNumStates; ++k) {
    double prior = 0;
    for (size_t i = 0; i < kNumStates; ++i) prior += b_[i] * p_.A[i][k];
    post[k] = prior * (L[k] + p_.epsilon);
    norm += post[k];
  }
  for (size_t k = 0; k < kNumStates; ++k) b_[k] = post[k] / norm;
  const int s = argmax(b_);
  if (s == kBreak) {
    b_ = {0, 0, 0, 0, 1};
    locked_ = true;
  }
  return s;
}

}  // namespace cranio::perception
