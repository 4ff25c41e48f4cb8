#include "plot/perception_plot.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace cranio::plot {
namespace {

const char* kNames[] = {"air", "outer cort.", "cancellous", "inner cort.", "breakthrough"};
const char* kColours[] = {"#9e9e9e", "#1f77b4", "#2ca02c", "#ff7f0e", "#d62728"};

}  // namespace

std::string confusion_svg(const perception::Scores& s, const std::string& title) {
  const int cell = 70, left = 110, top = 60, n = perception::kNumStates;
  std::ostringstream o;
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << left + n * cell + 20 << "' height='"
    << top + n * cell + 50 << "' font-family='sans-serif' font-size='12'>\n"
    << "<text x='10' y='20' font-size='14'>" << title << "</text>\n"
    << "<text x='" << left << "' y='45'>predicted →</text>\n";
  for (int t = 0; t < n; ++t) {
    int64_t row = 0;
    for (int p = 0; p < n; ++p) row += s.confusion[size_t(t)][size_t(p)];
    o << "<text x='5' y='" << top + t * cell + cell / 2 + 4 << "'>" << kNames[t] << "</text>\n";
    for (int p = 0; p < n; ++p) {
      const double f = row ? double(s.confusion[size_t(t)][size_t(p)]) / double(row) : 0;
      const int shade = static_cast<int>(255 - 200 * f);
      o << "<rect x='" << left + p * cell << "' y='" << top + t * cell << "' width='" << cell
        << "' height='" << cell << "' fill='rgb(" << shade << "," << shade
        << ",255)' stroke='#fff'/>"
        << "<text x='" << left + p * cell + cell / 2 << "' y='" << top + t * cell + cell / 2 + 4
        << "' text-anchor='middle' fill='" << (f > 0.5 ? "#fff" : "#000") << "'>"
        << std::round(f * 1000) / 10 << "%</text>\n";
    }
  }
  for (int p = 0; p < n; ++p)
    o << "<text x='" << left + p * cell + cell / 2 << "' y='" << top + n * cell + 16
      << "' text-anchor='middle' font-size='10'>" << kNames[p] << "</text>\n";
  o << "</svg>\n";
  return o.str();
}

std::string posterior_svg(const perception::Trial& t, const perception::TrialRun& r,
                          const std::string& title) {
  const int width = 1000, band = 140, left = 50, top = 30;
  const size_t n = t.cycles();
  const double sx = double(width - left - 10) / double(std::max<size_t>(1, n - 1));
  const bool abf = !r.belief.empty();
  const int panels = r.raw.empty() ? 1 : (abf ? 3 : 2);
  std::ostringstream o;
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='"
    << top + panels * (band + 20) + 30 << "' font-family='sans-serif' font-size='12'>\n"
    << "<text x='10' y='18' font-size='14'>" << title << "</text>\n";
  auto x = [&](size_t k) { return left + sx * double(k); };
  auto state_line = [&](const std::vector<int>& states, int y0, const char* colour,
                        const char* label) {
    o << "<text x='5' y='" << y0 - 4 << "'>" << label << "</text><polyline fill='none' stroke='"
      << colour << "' stroke-width='1.5' points='";
    for (size_t k = 0; k < states.size(); ++k)
      o << x(k) << "," << y0 + band - states[k] * band / 4.0 << " ";
    o << "'/>\n";
  };
  int y0 = top + 10;
  std::vector<int> truth(t.labels.begin(), t.labels.end());
  state_line(truth, y0, "#000", "truth (black), detector state (red): 0 air … 4 breakthrough");
  state_line(abf ? r.abf_state : r.raw_state, y0, "#d62728", "");
  auto probability_panel = [&](const std::vector<perception::Belief>& p, const char* label) {
    y0 += band + 20;
    o << "<text x='5' y='" << y0 - 4 << "'>" << label << "</text>"
      << "<rect x='" << left << "' y='" << y0 << "' width='" << width - left - 10 << "' height='"
      << band << "' fill='none' stroke='#ccc'/>\n";
    for (int c = 0; c < perception::kNumStates; ++c) {
      o << "<polyline fill='none' stroke='" << kColours[c] << "' stroke-width='1.2' points='";
      for (size_t k = 0; k < p.size(); ++k)
        o << x(k) << "," << y0 + band * (1 - p[k][size_t(c)]) << " ";
      o << "'/>\n";
    }
  };
  if (!r.raw.empty()) probability_panel(r.raw, "network posterior O_t");
  if (abf) probability_panel(r.belief, "ABF belief b_t");
  y0 += band + 20;
  for (int c = 0; c < perception::kNumStates; ++c)
    o << "<text x='" << left + c * 150 << "' y='" << y0 << "' fill='" << kColours[c] << "'>■ "
      << kNames[c] << "</text>";
  o << "<text x='" << width - 200 << "' y='" << y0 << "'>" << n * t.cycle_s
    << " s</text>\n</svg>\n";
  return o.str();
}

}  // namespace cranio::plot
