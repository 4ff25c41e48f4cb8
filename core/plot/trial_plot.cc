#include "plot/trial_plot.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace cranio::plot {
namespace {

constexpr int kLeft = 70, kPanelGap = 30, kForceH = 180, kSpecH = 200, kLabelH = 40;
const char* kLabelColours[5] = {"#dddddd", "#c0504d", "#f2c94c", "#4f81bd", "#222222"};
const char* kLabelNames[5] = {"air", "outer cortical", "cancellous", "inner cortical",
                              "breakthrough"};

// Colour map from 0 (quiet) to 1 (loud): dark blue → yellow.
std::string heat(double v) {
  v = std::clamp(v, 0.0, 1.0);
  const int r = static_cast<int>(255 * std::min(1.0, 2 * v));
  const int g = static_cast<int>(255 * std::clamp(2 * v - 0.3, 0.0, 1.0));
  const int b = static_cast<int>(255 * std::clamp(0.6 - v, 0.0, 1.0));
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", r, g, b);
  return buf;
}

}  // namespace

std::string trial_svg(const recording::Recording& rec, const TrialPlotOptions& o) {
  if (rec.wrench.empty() || rec.audio.empty())
    throw std::invalid_argument("the recording has no force or no audio");
  const double force_rate = rec.metadata.value("force_rate_hz", 1000.0);
  const double audio_rate = rec.metadata.value("audio_rate_hz", 44100.0);
  const double duration = rec.wrench.size() / force_rate;
  const int w = o.width_px;
  const int height = kForceH + kSpecH + kLabelH + 4 * kPanelGap + 20;
  auto x_of = [&](double t) { return kLeft + (w - kLeft - 20) * t / duration; };
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << height
    << "' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' "
       "fill='white'/>\n";
  // Panel 1: axial force (−Fy is the thrust pushing the tool back).
  int top = kPanelGap;
  double fmax = 1;
  for (const auto& f : rec.wrench) fmax = std::max(fmax, std::abs(f[1]));
  s << "<text x='5' y='" << top - 8 << "'>axial force (N), max " << std::round(fmax * 10) / 10
    << "</text>\n";
  s << "<rect x='" << kLeft << "' y='" << top << "' width='" << w - kLeft - 20 << "' height='"
    << kForceH
    << "' fill='none' stroke='#999'/>\n<polyline fill='none' stroke='#1f4e79' stroke-width='0.7' "
       "points='";
  const size_t stride = std::max<size_t>(1, rec.wrench.size() / static_cast<size_t>(2 * w));
  for (size_t i = 0; i < rec.wrench.size(); i += stride)
    s << x_of(i / force_rate) << "," << top + kForceH - kForceH * std::abs(rec.wrench[i][1]) / fmax
      << " ";
  s << "'/>\n";
  // Panel 2: spectrogram, Hann window, log magnitude normalised to the loudest bin.
  top += kForceH + kPanelGap;
  const int n = o.fft_size;
  const int columns = std::min<int>(w - kLeft - 20, static_cast<int>(rec.audio.size() / n));
  const int bins = static_cast<int>(o.max_frequency_hz / (audio_rate / n));
  std::vector<double> in(static_cast<size_t>(n));
  std::vector<fftw_complex> out(static_cast<size_t>(n / 2 + 1));
  fftw_plan plan = fftw_plan_dft_r2c_1d(n, in.data(), out.data(), FFTW_ESTIMATE);
  std::vector<std::vector<double>> mag(static_cast<size_t>(columns),
                                       std::vector<double>(static_cast<size_t>(bins)));
  double peak = -1e300;
  for (int c = 0; c < columns; ++c) {
    const size_t start = static_cast<size_t>(c) * (rec.audio.size() - static_cast<size_t>(n)) /
                         std::max(1, columns - 1);
    for (int k = 0; k < n; ++k)
      in[static_cast<size_t>(k)] =
          rec.audio[start + static_cast<size_t>(k)] * 0.5 * (1 - std::cos(2 * M_PI * k / (n - 1)));
    fftw_execute(plan);
    for (int b = 0; b < bins; ++b) {
      const double m = std::hypot(out[static_cast<size_t>(b)][0], out[static_cast<size_t>(b)][1]);
      mag[static_cast<size_t>(c)][static_cast<size_t>(b)] = 20 * std::log10(m + 1e-9);
      peak = std::max(peak, mag[static_cast<size_t>(c)][static_cast<size_t>(b)]);
    }
  }
  fftw_destroy_plan(plan);
  s << "<text x='5' y='" << top - 8 << "'>sound spectrogram, 0–" << o.max_frequency_hz / 1000
    << " kHz (60 dB range)</text>\n";
  const double cw = static_cast<double>(w - kLeft - 20) / columns,
               bh = static_cast<double>(kSpecH) / bins;
  for (int c = 0; c < columns; ++c)
    for (int b = 0; b < bins; ++b)
      s << "<rect x='" << kLeft + c * cw << "' y='" << top + kSpecH - (b + 1) * bh << "' width='"
        << cw + 0.3 << "' height='" << bh + 0.3 << "' fill='"
        << heat((mag[static_cast<size_t>(c)][static_cast<size_t>(b)] - peak + 60) / 60) << "'/>";
  s << "\n";
  // Panel 3: truth labels.
  top += kSpecH + kPanelGap;
  s << "<text x='5' y='" << top - 8 << "'>truth label</text>\n";
  size_t run = 0;
  for (size_t i = 1; i <= rec.labels.size(); ++i)
    if (i == rec.labels.size() || rec.labels[i] != rec.labels[run]) {
      s << "<rect x='" << x_of(run / force_rate) << "' y='" << top << "' width='"
        << x_of(i / force_rate) - x_of(run / force_rate) << "' height='" << kLabelH << "' fill='"
        << kLabelColours[std::min<int>(4, rec.labels[run])] << "'/>\n";
      run = i;
    }
  for (int l = 0; l < 5; ++l)
    s << "<rect x='" << kLeft + 140 * l << "' y='" << top + kLabelH + 8
      << "' width='12' height='12' fill='" << kLabelColours[l] << "' stroke='#666'/><text x='"
      << kLeft + 140 * l + 16 << "' y='" << top + kLabelH + 18 << "'>" << l << " " << kLabelNames[l]
      << "</text>\n";
  s << "<text x='" << w - 60 << "' y='" << height - 4 << "'>" << std::round(duration * 10) / 10
    << " s</text>\n</svg>\n";
  return s.str();
}

}  // namespace cranio::plot
