// A scatter plot as SVG: named series of (x, y) points on linear or log axes, with optional
// reference lines y = k·x (a calibration plot's diagonal). For the registration campaign's
// basin and TRE-calibration figures (cranio-registration-eval --svg-…).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace cranio::plot {

struct ScatterSeries {
  std::string name, colour;  // colour: an SVG colour ("#1f77b4")
  std::vector<std::pair<double, double>> points;
};

struct ScatterOptions {
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;      // points outside are clamped to the edge
  std::vector<std::pair<double, std::string>> diagonals;  // y = k·x with a label
  std::vector<std::pair<double, std::string>> horizontals;  // y = c with a label
  int width_px = 720, height_px = 420;
};

std::string scatter_svg(const std::vector<ScatterSeries>& series, const ScatterOptions& options);

}  // namespace cranio::plot
