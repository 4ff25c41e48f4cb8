#include "simulation/sound_synth.h"

#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cranio::simulation {

std::vector<float> load_wav_mono(const std::filesystem::path& file, double rate_hz) {
  SF_INFO info{};
  SNDFILE* f = sf_open(file.c_str(), SFM_READ, &info);
  if (!f)
    throw std::runtime_error("cannot read sound " + file.string() + ": " + sf_strerror(nullptr));
  std::vector<float> interleaved(static_cast<size_t>(info.frames) *
                                 static_cast<size_t>(info.channels));
  sf_readf_float(f, interleaved.data(), info.frames);
  sf_close(f);
  std::vector<float> mono(static_cast<size_t>(info.frames));
  for (sf_count_t i = 0; i < info.frames; ++i) {
    double s = 0;
    for (int c = 0; c < info.channels; ++c)
      s += interleaved[static_cast<size_t>(i * info.channels + c)];
    mono[static_cast<size_t>(i)] = static_cast<float>(s / info.channels);
  }
  if (mono.empty()) throw std::runtime_error("sound " + file.string() + " is empty");
  const double ratio = info.samplerate / rate_hz;
  std::vector<float> out(static_cast<size_t>(mono.size() / ratio));
  for (size_t i = 0; i < out.size(); ++i) {
    const double x = i * ratio;
    const size_t a = static_cast<size_t>(x);
    const size_t b = std::min(a + 1, mono.size() - 1);
    const double w = x - a;
    out[i] = static_cast<float>((1 - w) * mono[a] + w * mono[b]);
  }
  return out;
}

SoundSynth::SoundSynth(const SoundParams& params, const CutterParams& cutter, uint64_t seed,
                       std::vector<float> background)
    : p_(params), cutter_(cutter), rng_(seed), background_(std::move(background)) {
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  for (int k = 0; k <= p_.harmonics + 1; ++k) phase_offsets_.push_back(phase(rng_));
  const double f0 = cutter_.spindle_rpm / 60.0;
  for (int k = 0; k <= p_.harmonics; ++k) {
    const double f = (k == 0 ? cutter_.flutes : k) * f0;
    const auto rotor = std::polar(1.0, 2 * M_PI * f / p_.rate_hz);
    rotor_re_.push_back(rotor.real());
    rotor_im_.push_back(rotor.imag());
  }
  phasor_re_.assign(rotor_re_.size(), 1.0);
  phasor_im_.assign(rotor_re_.size(), 0.0);
}

double SoundSynth::tone_frequency_hz(int k) const {
  return (k == 0 ? cutter_.flutes : k) * cutter_.spindle_rpm / 60.0;
}

void SoundSynth::synthesize(const StepAcoustics& step, int count, float* out) {
  const double dt = 1.0 / p_.rate_hz;
  const double force = std::max(0.0, step.force_n);
  const double cutting = force > 0.05 ? 1.0 : 0.0;
  const double targets[3] = {
      p_.cut_amplitude_per_n * force, p_.tooth_amplitude_per_n * force,
      cutting * p_.resonance_gain *
          std::exp(-std::max(0.0, step.remaining_mm) / p_.resonance_length_mm)};
  if (step.burst && burst_left_s_ <= 0) burst_left_s_ = p_.burst_duration_s;
  // Amplitudes slew over ~2 ms so a step change does not click.
  const double slew = 1.0 - std::exp(-dt / 0.002);
  {
    // The exact phase at this call's first sample: sin(2π f t + φ) is the phasor's imaginary part.
    const double t = static_cast<double>(n_) * dt;
    for (size_t k = 0; k < phasor_re_.size(); ++k) {
      const double f = tone_frequency_hz(static_cast<int>(k));
      const auto phasor =
          std::polar(1.0, std::fmod(2 * M_PI * f * t, 2 * M_PI) + phase_offsets_[k]);
      phasor_re_[k] = phasor.real();
      phasor_im_[k] = phasor.imag();
    }
  }
  const size_t tones = phasor_re_.size();
  double* re = phasor_re_.data();
  double* im = phasor_im_.data();
  const double* rot_re = rotor_re_.data();
  const double* rot_im = rotor_im_.data();
  for (int i = 0; i < count; ++i, ++n_) {
    for (int a = 0; a < 3; ++a) smoothed_[a] += slew * (targets[a] - smoothed_[a]);
    double s = 0;
    if (step.spindle_on) {
      for (int k = 1; k <= p_.harmonics; ++k) {
        double a_k = (p_.idle_amplitude + smoothed_[0]) / k;
        if (k == p_.resonance_harmonic) a_k += smoothed_[2];
        s += a_k * im[static_cast<size_t>(k)];
      }
      s += smoothed_[1] * im[0];
      s += (0.002 + p_.broadband_per_n * force) * gauss_(rng_);
    }
    if (burst_left_s_ > 0) {
      s += p_.burst_amplitude * gauss_(rng_);
      burst_left_s_ -= dt;
    }
    if (!background_.empty()) {
      s += p_.background_gain * background_[background_at_];
      background_at_ = (background_at_ + 1) % background_.size();
    }
    out[i] = static_cast<float>(std::clamp(s, -1.0, 1.0));
    for (size_t k = 0; k < tones; ++k) {
      const double r = re[k], m = im[k];
      re[k] = r * rot_re[k] - m * rot_im[k];
      im[k] = r * rot_im[k] + m * rot_re[k];
    }
  }
}

}  // namespace cranio::simulation
