#include "perception/dataset.h"

#include "robot/tool_twist.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cranio::perception {

Trial make_trial(const recording::Recording& rec, const FeatureConfig& config,
                 const std::string& name, size_t first_cycle, bool require_labels) {
  const double force_hz = rec.metadata.value("force_rate_hz", 0.0);
  const double audio_hz = rec.metadata.value("audio_rate_hz", 0.0);
  if (force_hz != config.force_rate_hz || audio_hz != config.audio_rate_hz)
    throw std::invalid_argument(
        name + ": recorded at " + std::to_string(force_hz) + " Hz force / " +
        std::to_string(audio_hz) + " Hz audio, the features expect " +
        std::to_string(config.force_rate_hz) + " / " + std::to_string(config.audio_rate_hz));
  if (require_labels && rec.metadata.value("labels", "") != "truth")
    throw std::invalid_argument(name + ": has no truth labels (metadata.labels is not \"truth\")");
  if (rec.cycles.empty()) throw std::invalid_argument(name + ": has no control cycles");
  const size_t per_cycle = static_cast<size_t>(std::lround(force_hz * config.cycle_s));
  const size_t cycles = std::min(rec.cycles.size(), rec.wrench.size() / per_cycle);
  Trial t;
  t.name = name;
  t.seed = rec.metadata.value("seed", uint64_t{0});
  t.dim = config.frame_dim();
  t.cycle_s = config.cycle_s;
  if (first_cycle >= cycles) throw std::invalid_argument(name + ": first cycle past the end");
  t.first_cycle = first_cycle;
  t.frames.resize((cycles - first_cycle) * static_cast<size_t>(t.dim));
  t.labels.resize(cycles - first_cycle);
  for (size_t i = 0; i < rec.labels.size(); ++i) {
    const int l = rec.labels[i];
    if (l >= kNumStates)
      throw std::invalid_argument(name + ": label " + std::to_string(l) + " out of range");
    if (t.onset_s[static_cast<size_t>(l)] < 0)
      t.onset_s[static_cast<size_t>(l)] = static_cast<double>(i) / force_hz;
  }
  StreamingFeatures features(config);
  std::vector<double> wrench(6 * per_cycle);
  const auto& twist = rec.metadata.value("tool_twist", nlohmann::json::object());
  const double psi_rad = twist.is_object() && twist.value("psi_deg", nlohmann::json()).is_number()
                             ? twist["psi_deg"].get<double>() * 3.14159265358979323846 / 180
                             : 0.0;
  size_t audio_from = static_cast<size_t>(
      std::llround(static_cast<double>(first_cycle) * audio_hz * config.cycle_s));
  for (size_t k = first_cycle; k < cycles; ++k) {
    for (size_t s = 0; s < per_cycle; ++s)
      std::copy_n(rec.wrench[k * per_cycle + s].begin(), 6, wrench.begin() + 6 * s);
    // A session that turned its tool fed the perception the wrench in the plan's frame.
    if (psi_rad != 0) robot::untwist_wrench(wrench.data(), wrench.data(), per_cycle, psi_rad);
    const size_t audio_to = std::min(
        rec.audio.size(),
        static_cast<size_t>(std::llround(static_cast<double>(k + 1) * audio_hz * config.cycle_s)));
    const auto& c = rec.cycles[k];
    CycleSamples cs;
    cs.wrench = wrench.data();
    cs.wrench_count = per_cycle;
    cs.audio = rec.audio.data() + audio_from;
    cs.audio_count = audio_to - audio_from;
    cs.progress = c.progress;
    cs.T_base_tcp.translation() =
        Eigen::Vector3d(c.tcp_measured[0], c.tcp_measured[1], c.tcp_measured[2]);
    cs.T_base_tcp.linear() = Eigen::Quaterniond(c.tcp_measured[3], c.tcp_measured[4],
                                                c.tcp_measured[5], c.tcp_measured[6])
                                 .normalized()
                                 .toRotationMatrix();
    features.push(cs, t.frames.data() + (k - first_cycle) * static_cast<size_t>(t.dim));
    const size_t last = k * per_cycle + per_cycle - 1;
    t.labels[k - first_cycle] = last < rec.labels.size() ? rec.labels[last] : 0;
    audio_from = audio_to;
  }
  return t;
}

std::vector<Trial> load_trials(const std::filesystem::path& folder, const FeatureConfig& config) {
  if (!std::filesystem::is_directory(folder))
    throw std::invalid_argument(folder.string() + " is not a folder of recordings");
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(folder))
    if (e.path().extension() == ".crec") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw std::invalid_argument(folder.string() + " holds no .crec recordings");
  std::vector<Trial> trials;
  for (const auto& f : files)
    trials.push_back(make_trial(recording::read(f), config, f.filename().string()));
  return trials;
}

Normalization fit_normalization(const std::vector<Trial>& trials) {
  if (trials.empty()) throw std::invalid_argument("no trials to fit the normalisation on");
  const size_t dim = static_cast<size_t>(trials.front().dim);
  std::vector<double> sum(dim, 0), sq(dim, 0);
  double n = 0;
  for (const auto& t : trials)
    for (size_t k = 0; k < t.cycles(); ++k) {
      const float* f = t.frame(k);
      for (size_t i = 0; i < dim; ++i) {
        sum[i] += f[i];
        sq[i] += double(f[i]) * f[i];
      }
      n += 1;
    }
  Normalization norm;
  for (size_t i = 0; i < dim; ++i) {
    const double m = sum[i] / n;
    norm.mean.push_back(static_cast<float>(m));
    norm.std.push_back(
        static_cast<float>(std::max(1e-6, std::sqrt(std::max(0.0, sq[i] / n - m * m)))));
  }
  return norm;
}

}  // namespace cranio::perception
