#include "perception/features.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>

namespace cranio::perception {
namespace {

// FFTW's planner is not thread-safe; executing a plan is.
std::mutex& fftw_planner_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

nlohmann::json FeatureConfig::to_json() const {
  return {{"cycle_s", cycle_s},
          {"force_rate_hz", force_rate_hz},
          {"audio_rate_hz", audio_rate_hz},
          {"fft_size", fft_size},
          {"sound_bands", sound_bands},
          {"band_low_hz", band_low_hz},
          {"band_high_hz", band_high_hz},
          {"depth_scale_mm", depth_scale_mm},
          {"frame_dim", frame_dim()}};
}

FeatureConfig FeatureConfig::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("feature config must be a JSON object");
  FeatureConfig c;
  auto num = [&](const char* key, double& v) {
    if (!j.contains(key)) return;
    if (!j[key].is_number())
      throw std::invalid_argument(std::string("feature.") + key + " must be a number");
    v = j[key].get<double>();
  };
  auto integer = [&](const char* key, int& v) {
    if (!j.contains(key)) return;
    if (!j[key].is_number_integer())
      throw std::invalid_argument(std::string("feature.") + key + " must be an integer");
    v = j[key].get<int>();
  };
  num("cycle_s", c.cycle_s);
  num("force_rate_hz", c.force_rate_hz);
  num("audio_rate_hz", c.audio_rate_hz);
  integer("fft_size", c.fft_size);
  integer("sound_bands", c.sound_bands);
  num("band_low_hz", c.band_low_hz);
  num("band_high_hz", c.band_high_hz);
  num("depth_scale_mm", c.depth_scale_mm);
  num("speed_smoothing", c.speed_smoothing);
  if (!(c.speed_smoothing > 0 && c.speed_smoothing <= 1))
    throw std::invalid_argument("feature.speed_smoothing must be in (0, 1]");
  if (c.fft_size < 64 || c.fft_size > 65536)
    throw std::invalid_argument("feature.fft_size must be in [64, 65536]");
  if (c.sound_bands < 1 || c.sound_bands > 256)
    throw std::invalid_argument("feature.sound_bands must be in [1, 256]");
  if (!(c.band_low_hz > 0 && c.band_high_hz > c.band_low_hz &&
        c.band_high_hz <= c.audio_rate_hz / 2))
    throw std::invalid_argument(
        "feature bands must satisfy 0 < band_low_hz < band_high_hz <= audio_rate_hz/2");
  if (!(c.cycle_s > 0) || !(c.force_rate_hz > 0) || !(c.depth_scale_mm > 0))
    throw std::invalid_argument("feature.cycle_s, force_rate_hz and depth_scale_mm must be > 0");
  if (j.contains("frame_dim") && j["frame_dim"] != c.frame_dim())
    throw std::invalid_argument("feature.frame_dim does not match the other fields");
  return c;
}

std::string FeatureConfig::mismatch(const FeatureConfig& o) const {
  const nlohmann::json a = to_json(), b = o.to_json();
  for (const auto& [key, value] : a.items())
    if (b.at(key) != value)
      return "feature." + key + " is " + value.dump() + " here but " + b.at(key).dump() +
             " in the model";
  return {};
}

std::vector<std::string> feature_names(const FeatureConfig& c) {
  std::vector<std::string> n = {"Fx_N",   "Fy_N",         "Fz_N",       "Tx_Nmm",       "Ty_Nmm",
                                "Tz_Nmm", "force_norm_N", "force_sd_N", "force_delta_N"};
  for (int b = 0; b < c.sound_bands; ++b) n.push_back("sound_band_" + std::to_string(b));
  n.push_back("sound_log_rms");
  n.push_back("progress");
  n.push_back("depth_along_tool");
  n.push_back("tool_speed_mm_s");
  return n;
}

StreamingFeatures::StreamingFeatures(const FeatureConfig& config)
    : config_(config),
      ring_(static_cast<size_t>(config.fft_size), 0.0),
      window_(static_cast<size_t>(config.fft_size)),
      fft_in_(static_cast<size_t>(config.fft_size)),
      fft_out_(static_cast<size_t>(config.fft_size / 2 + 1)) {
  const int n = config.fft_size;
  for (int i = 0; i < n; ++i)
    window_[static_cast<size_t>(i)] = 0.5 - 0.5 * std::cos(2 * M_PI * i / n);
  {
    std::lock_guard lock(fftw_planner_mutex());
    plan_ = fftw_plan_dft_r2c_1d(n, fft_in_.data(), fft_out_.data(), FFTW_ESTIMATE);
  }
  if (!plan_) throw std::runtime_error("FFTW could not plan the sound transform");
  const double bin_hz = config.audio_rate_hz / n;
  int last = 0;
  for (int b = 0; b <= config.sound_bands; ++b) {
    const double f = config.band_low_hz * std::pow(config.band_high_hz / config.band_low_hz,
                                                   double(b) / config.sound_bands);
    // Every band gets at least one bin of its own.
    int bin = std::max(b == 0 ? 1 : last + 1, static_cast<int>(std::lround(f / bin_hz)));
    bin = std::min(bin, n / 2);
    band_edges_.push_back(bin);
    last = bin;
  }
}

StreamingFeatures::~StreamingFeatures() {
  std::lock_guard lock(fftw_planner_mutex());
  fftw_destroy_plan(plan_);
}

void StreamingFeatures::reset() {
  std::fill(ring_.begin(), ring_.end(), 0.0);
  ring_pos_ = 0;
  last_force_n_ = last_depth_mm_ = speed_mm_s_ = 0;
  have_origin_ = false;
}

void StreamingFeatures::push(const CycleSamples& c, float* out) {
  // Force: the cycle's mean (an anti-alias boxcar down to 100 Hz), the spread of |F| within
  // the cycle (the chatter above 100 Hz) and the change of |F| since the last cycle.
  std::array<double, 6> mean{};
  double norm_sum = 0, norm_sq = 0;
  for (size_t k = 0; k < c.wrench_count; ++k) {
    const double* w = c.wrench + 6 * k;
    for (size_t a = 0; a < 6; ++a) mean[a] += w[a];
    const double f = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    norm_sum += f;
    norm_sq += f * f;
  }
  const double nw = std::max<size_t>(1, c.wrench_count);
  for (size_t a = 0; a < 6; ++a) out[a] = static_cast<float>(mean[a] / nw);
  const double force_n = norm_sum / nw;
  const double var = std::max(0.0, norm_sq / nw - force_n * force_n);
  out[6] = static_cast<float>(force_n);
  out[7] = static_cast<float>(std::sqrt(var));
  out[8] = static_cast<float>(force_n - last_force_n_);
  last_force_n_ = force_n;

  // Sound: a Hann-windowed FFT of the newest fft_size samples, pooled into log-spaced bands.
  const size_t n = ring_.size();
  double sq = 0;
  for (size_t k = 0; k < c.audio_count; ++k) {
    const double s = c.audio[k];
    sq += s * s;
    ring_[ring_pos_] = s;
    ring_pos_ = (ring_pos_ + 1) % n;
  }
  for (size_t i = 0; i < n; ++i) fft_in_[i] = ring_[(ring_pos_ + i) % n] * window_[i];
  fftw_execute(plan_);
  float* sound = out + config_.force_dim();
  for (int b = 0; b < config_.sound_bands; ++b) {
    const int lo = band_edges_[static_cast<size_t>(b)],
              hi = band_edges_[static_cast<size_t>(b) + 1];
    double p = 0;
    for (int k = lo; k < hi; ++k) {
      const auto& z = fft_out_[static_cast<size_t>(k)];
      p += z[0] * z[0] + z[1] * z[1];
    }
    sound[b] = static_cast<float>(std::log10(1e-12 + p / std::max(1, hi - lo)));
  }
  sound[config_.sound_bands] =
      static_cast<float>(0.5 * std::log10(1e-12 + sq / std::max<size_t>(1, c.audio_count)));

  // Prior: progress along the plan, how far the tip has gone along the tool axis it had
  // at the start of the run (the depth a surgeon feels, in units of depth_scale_mm).
  const Eigen::Vector3d p_mm = c.T_base_tcp.translation();
  if (!have_origin_) {
    origin_mm_ = p_mm;
    axis0_ = c.T_base_tcp.linear().col(1);  // the TCP's Y axis is the tool axis
    have_origin_ = true;
  }
  float* prior = sound + config_.sound_dim();
  prior[0] = static_cast<float>(c.progress);
  const double depth_mm = (p_mm - origin_mm_).dot(axis0_);
  prior[1] = static_cast<float>(depth_mm / config_.depth_scale_mm);
  // How fast the tip advances: the cutting force scales with it, so a slow feed in cortical
  // bone must not look like the force drop of a breakthrough.
  speed_mm_s_ += config_.speed_smoothing * ((depth_mm - last_depth_mm_) / config_.cycle_s - speed_mm_s_);
  last_depth_mm_ = depth_mm;
  prior[2] = static_cast<float>(speed_mm_s_);
}

}  // namespace cranio::perception
