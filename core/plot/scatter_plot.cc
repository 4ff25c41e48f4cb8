#include "plot/scatter_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace cranio::plot {
namespace {

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

std::string tick_label(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

std::string escaped(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

struct Axis {
  double lo, hi;
  bool log;
  double px0, px1;  // pixel positions of lo and hi
  double operator()(double v) const {
    v = std::clamp(v, lo, hi);
    const double f = log ? (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo))
                         : (v - lo) / (hi - lo);
    return px0 + f * (px1 - px0);
  }
  std::vector<double> ticks() const {
    std::vector<double> t;
    if (log) {
      for (double d = std::pow(10, std::floor(std::log10(lo))); d <= hi * 1.0001; d *= 10)
        if (d >= lo * 0.9999) t.push_back(d);
    } else {
      const double step = std::pow(10, std::floor(std::log10((hi - lo) / 4)));
      for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9; v += step) t.push_back(v);
    }
    return t;
  }
};

}  // namespace

std::string scatter_svg(const std::vector<ScatterSeries>& series, const ScatterOptions& o) {
  if (!(o.x_max > o.x_min && o.y_max > o.y_min) || (o.log_x && !(o.x_min > 0)) ||
      (o.log_y && !(o.y_min > 0)))
    throw std::invalid_argument("scatter_svg: empty or non-positive log range");
  const double left = 70, right = 230, top = 40, bottom = 55;  // the legend on the right
  const Axis X{o.x_min, o.x_max, o.log_x, left, o.width_px - right};
  const Axis Y{o.y_min, o.y_max, o.log_y, o.height_px - bottom, top};
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << o.width_px << "' height='"
    << o.height_px << "' font-family='sans-serif' font-size='12'>\n"
    << "<rect width='100%' height='100%' fill='white'/>\n"
    << "<text x='" << num(o.width_px / 2.0) << "' y='20' text-anchor='middle' font-size='14'>"
    << escaped(o.title) << "</text>\n";
  for (const double t : X.ticks())
    s << "<line x1='" << num(X(t)) << "' y1='" << num(Y.px0) << "' x2='" << num(X(t)) << "' y2='"
      << num(Y.px1) << "' stroke='#ddd'/><text x='" << num(X(t)) << "' y='" << num(Y.px0 + 16)
      << "' text-anchor='middle'>" << tick_label(t) << "</text>\n";
  for (const double t : Y.ticks())
    s << "<line x1='" << num(X.px0) << "' y1='" << num(Y(t)) << "' x2='" << num(X.px1) << "' y2='"
      << num(Y(t)) << "' stroke='#ddd'/><text x='" << num(X.px0 - 6) << "' y='" << num(Y(t) + 4)
      << "' text-anchor='end'>" << tick_label(t) << "</text>\n";
  s << "<rect x='" << num(X.px0) << "' y='" << num(Y.px1) << "' width='" << num(X.px1 - X.px0)
    << "' height='" << num(Y.px0 - Y.px1) << "' fill='none' stroke='black'/>\n";
  s << "<text x='" << num((X.px0 + X.px1) / 2) << "' y='" << num(o.height_px - 15.0)
    << "' text-anchor='middle'>" << escaped(o.x_label) << "</text>\n";
  s << "<text transform='translate(18," << num((Y.px0 + Y.px1) / 2)
    << ") rotate(-90)' text-anchor='middle'>" << escaped(o.y_label) << "</text>\n";
  // Reference lines, sampled so they bend correctly on log axes.
  for (const auto& [k, label] : o.diagonals) {
    s << "<polyline fill='none' stroke='#888' stroke-dasharray='5,4' points='";
    for (int i = 0; i <= 60; ++i) {
      const double f = i / 60.0;
      const double x =
          o.log_x ? o.x_min * std::pow(o.x_max / o.x_min, f) : o.x_min + f * (o.x_max - o.x_min);
      if (k * x < o.y_min || k * x > o.y_max) continue;
      s << num(X(x)) << "," << num(Y(k * x)) << " ";
    }
    // The label near where the line enters the plot (lines of different slopes part there on
    // log axes), just right of and below the line.
    const double x_start = std::max(o.x_min, o.y_min / k);
    const double x_label = o.log_x ? x_start * 1.6 : x_start + 0.05 * (o.x_max - o.x_min);
    s << "'/><text x='" << num(X(x_label) + 6) << "' y='" << num(Y(k * x_label) + 4)
      << "' fill='#555'>" << escaped(label) << "</text>\n";
  }
  for (const auto& [c, label] : o.horizontals)
    s << "<line x1='" << num(X.px0) << "' y1='" << num(Y(c)) << "' x2='" << num(X.px1) << "' y2='"
      << num(Y(c)) << "' stroke='#c33' stroke-dasharray='3,3'/><text x='" << num(X.px1 - 4)
      << "' y='" << num(Y(c) - 4) << "' text-anchor='end' fill='#c33'>" << escaped(label)
      << "</text>\n";
  double legend_y = top + 10;
  for (const auto& ser : series) {
    for (const auto& [x, y] : ser.points)
      if (std::isfinite(x) && std::isfinite(y))
        s << "<circle cx='" << num(X(x)) << "' cy='" << num(Y(y)) << "' r='2.5' fill='"
          << ser.colour << "' fill-opacity='0.7'/>\n";
    s << "<circle cx='" << num(X.px1 + 18) << "' cy='" << num(legend_y) << "' r='4' fill='"
      << ser.colour << "'/><text x='" << num(X.px1 + 28) << "' y='" << num(legend_y + 4) << "'>"
      << escaped(ser.name) << " (" << ser.points.size() << ")</text>\n";
    legend_y += 18;
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace cranio::plot
