// An SVG of one recording: force, sound spectrogram and truth labels on one time axis, so a
// reader can see the layers in the signals. The spectrogram uses FFTW.
#pragma once

#include <string>

#include "recording/recording.h"

namespace cranio::plot {

struct TrialPlotOptions {
  double max_frequency_hz = 8000;
  int fft_size = 1024;
  int width_px = 1000;
};

// Throws std::invalid_argument for a recording without force or audio.
std::string trial_svg(const recording::Recording& rec, const TrialPlotOptions& options = {});

}  // namespace cranio::plot
