// The sizes of the CMA-TCN-Transformer (paper Fig. CMA_arch), shared by the libtorch network
// that trains it and the Eigen engine that runs it in the control cycle.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace cranio::perception {

inline constexpr int kNumStates = 5;
// Bone-layer states, in the order of DESIGN.md and the perception ABI.
enum State : int { kAir = 0, kCort1 = 1, kCanc = 2, kCort2 = 3, kBreak = 4 };

enum class Modalities { kFused, kForce, kSound };  // the paper's ablation: both, or one

struct NetConfig {
  Modalities modalities = Modalities::kFused;
  int window = 32;   // frames (10 ms each) the attention stages see
  int d_model = 32;  // width of every branch and of the fused sequence
  int heads = 4;
  int ffn = 64;        // hidden width of the attention blocks' feed-forward part
  int tcn_levels = 3;  // force TCN residual blocks, dilation 1, 2, 4, …
  int tcn_kernel = 3;
  int sound_layers = 2;  // 1-D convolutions before squeeze-and-excitation
  int sound_kernel = 3;
  int se_reduction = 4;
  int se_window = 8;  // the causal squeeze averages this many frames
  int prior_hidden = 16;
  int trend_kernel = 5;
  int transformer_layers = 1;
  int td_kernel = 3;     // eq. (4)
  double dropout = 0.1;  // training only

  bool has_force() const { return modalities != Modalities::kSound; }
  bool has_sound() const { return modalities != Modalities::kForce; }
  // Frames of history the convolutional branches need before the window (their receptive
  // field minus one), so a window's features equal those of an endless causal stream.
  int history() const;
  int chunk() const { return window + history(); }

  nlohmann::json to_json() const;
  static NetConfig from_json(const nlohmann::json& j);  // throws std::invalid_argument
};

std::string to_string(Modalities m);
Modalities modalities_from_string(const std::string& s);  // throws std::invalid_argument

}  // namespace cranio::perception
