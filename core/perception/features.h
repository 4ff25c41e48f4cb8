// Streaming, causal preprocessing of one control cycle's sensor samples into the feature
// frame the network reads: force statistics, a log-band sound spectrum and the progress prior.
// The same code runs in training (over recordings) and in the control cycle, so the two can
// never disagree. After construction, push() allocates nothing.
#pragma once

#include <fftw3.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

namespace cranio::perception {

// What the frames contain; saved with a model and checked by the plugin on load.
struct FeatureConfig {
  double cycle_s = 0.01;
  double force_rate_hz = 1000;
  double audio_rate_hz = 44100;
  int fft_size = 1024;   // samples in the sound window ending at the newest sample
  int sound_bands = 24;  // log-spaced between the two edges below
  double band_low_hz = 200, band_high_hz = 20000;
  double depth_scale_mm = 10;  // the position prior is depth along the tool axis / this
  double speed_smoothing = 0.3;  // EMA weight of the newest cycle in the tool-speed prior

  int force_dim() const { return 9; }
  int sound_dim() const { return sound_bands + 1; }
  int prior_dim() const { return 3; }
  int frame_dim() const { return force_dim() + sound_dim() + prior_dim(); }

  nlohmann::json to_json() const;
  static FeatureConfig from_json(const nlohmann::json& j);  // throws std::invalid_argument
  // Empty when equal, else which field differs and how.
  std::string mismatch(const FeatureConfig& other) const;
};

// One cycle of raw input, as the perception ABI hands it over.
struct CycleSamples {
  const double* wrench = nullptr;  // 6 × wrench_count
  size_t wrench_count = 0;
  const float* audio = nullptr;
  size_t audio_count = 0;
  double progress = 0;
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();
};

class StreamingFeatures {
 public:
  explicit StreamingFeatures(const FeatureConfig& config);
  ~StreamingFeatures();
  StreamingFeatures(const StreamingFeatures&) = delete;
  StreamingFeatures& operator=(const StreamingFeatures&) = delete;

  void reset();
  // Fills out[0 .. frame_dim) with the raw (unnormalised) frame of this cycle.
  void push(const CycleSamples& cycle, float* out);

  const FeatureConfig& config() const { return config_; }

 private:
  FeatureConfig config_;
  std::vector<double> ring_;  // the last fft_size audio samples
  size_t ring_pos_ = 0;
  std::vector<double> window_, fft_in_;
  std::vector<fftw_complex> fft_out_;
  fftw_plan plan_ = nullptr;
  std::vector<int> band_edges_;  // fft bins, sound_bands + 1 of them
  double last_force_n_ = 0, last_depth_mm_ = 0, speed_mm_s_ = 0;
  bool have_origin_ = false;
  Eigen::Vector3d origin_mm_ = Eigen::Vector3d::Zero(), axis0_ = Eigen::Vector3d::UnitY();
};

// The names of the frame's entries, for docs and plots.
std::vector<std::string> feature_names(const FeatureConfig& config);

}  // namespace cranio::perception
