#include "planning/contours.h"

#include "util/format.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace cranio::planning {
namespace {

enum class LineResult { kOk, kNoHit, kNoInner, kBadThickness };

struct LinePair {
  LineResult result = LineResult::kNoHit;
  double outer_z = 0, inner_z = 0;
};

LinePair pair_line(std::vector<WallHit> hits, const PlanRequest& req, bool trust_facing) {
  // Duplicate triangles (common in CT exports) report the same crossing twice.
  hits.erase(std::unique(hits.begin(), hits.end(),
                         [](const WallHit& a, const WallHit& b) {
                           return std::abs(a.z_mm - b.z_mm) < 1e-6 && a.facing == b.facing;
                         }),
             hits.end());
  if (hits.empty()) return {};
  // With trustworthy normals an inward-facing first crossing means the outer surface has a
  // hole here: we would be looking at the inner surface.
  if (trust_facing && hits.front().facing < 0) return {LineResult::kNoHit, 0, 0};
  if (hits.size() < 2) return {LineResult::kNoInner, hits[0].z_mm, 0};
  LinePair p{LineResult::kOk, hits[0].z_mm, hits[1].z_mm};
  // Bone intervals [h(2k+1), h(2k)]; merge while the air gap below is thinner than the limit.
  for (size_t k = 2; k + 1 < hits.size(); k += 2) {
    if (p.inner_z - hits[k].z_mm >= req.merge_gap_mm) break;
    p.inner_z = hits[k + 1].z_mm;
  }
  const double t = p.outer_z - p.inner_z;
  if (t < req.min_thickness_mm || t > req.max_thickness_mm) p.result = LineResult::kBadThickness;
  return p;
}

// Fills runs of invalid samples up to `max_run` long by circular linear interpolation.
// Returns false if a longer run exists.
bool fill_short_gaps(std::vector<LinePair>& lines, std::vector<bool>& filled, int max_run) {
  const int m = static_cast<int>(lines.size());
  int first_ok = -1;
  for (int j = 0; j < m; ++j)
    if (lines[j].result == LineResult::kOk) {
      first_ok = j;
      break;
    }
  if (first_ok < 0) return false;
  bool all_filled = true;
  int j = first_ok;
  for (int step = 0; step < m;) {
    int next = (j + 1) % m;
    int run = 0;
    while (lines[next].result != LineResult::kOk && run < m) {
      next = (next + 1) % m;
      ++run;
    }
    if (run > 0) {
      if (run > max_run) {
        all_filled = false;
      } else {
        for (int r = 1; r <= run; ++r) {
          const double w = static_cast<double>(r) / (run + 1);
          auto& line = lines[(j + r) % m];
          line.outer_z = (1 - w) * lines[j].outer_z + w * lines[next].outer_z;
          line.inner_z = (1 - w) * lines[j].inner_z + w * lines[next].inner_z;
          filled[(j + r) % m] = true;
        }
      }
    }
    step += run + 1;
    j = next;
  }
  if (all_filled)
    for (int k = 0; k < m; ++k)
      if (filled[k]) lines[k].result = LineResult::kOk;
  return all_filled;
}

}  // namespace

nlohmann::json phi_ranges_deg(const std::vector<bool>& flagged) {
  nlohmann::json out = nlohmann::json::array();
  const int m = static_cast<int>(flagged.size());
  const double step = 360.0 / m;
  int j = 0;
  while (j < m) {
    if (!flagged[j]) {
      ++j;
      continue;
    }
    const int start = j;
    while (j < m && flagged[j]) ++j;
    out.push_back({{"from_deg", std::round(start * step * 10) / 10},
                   {"to_deg", std::round((j - 1) * step * 10) / 10}});
  }
  return out;
}

namespace {

std::string describe(const nlohmann::json& ranges) {
  std::ostringstream s;
  for (size_t i = 0; i < ranges.size() && i < 4; ++i) {
    if (i) s << ", ";
    s << ranges[i]["from_deg"].get<double>() << "°–" << ranges[i]["to_deg"].get<double>() << "°";
  }
  if (ranges.size() > 4) s << " and " << ranges.size() - 4 << " more";
  return s.str();
}

void fail_where(const std::vector<LinePair>& lines, LineResult what, const std::string& code,
                const std::string& message) {
  std::vector<bool> flagged(lines.size());
  for (size_t j = 0; j < lines.size(); ++j) flagged[j] = lines[j].result == what;
  const auto ranges = phi_ranges_deg(flagged);
  if (ranges.empty()) return;
  throw PlanError(code, message + " at φ " + describe(ranges), {{"phi_ranges", ranges}});
}

}  // namespace

Contours extract_contours(const WallIntersector& walls, const CylinderFrame& frame,
                          const PlanRequest& req) {
  const int m = walls.angle_count();
  std::vector<std::vector<WallHit>> all(static_cast<size_t>(m));
  int outward_first = 0, any = 0;
  for (int j = 0; j < m; ++j) {
    all[j] = walls.hits(j);
    if (!all[j].empty()) {
      ++any;
      if (all[j].front().facing > 0) ++outward_first;
    }
  }
  // Normals are trusted only when they are overwhelmingly consistent.
  const bool trust_facing = any > 0 && outward_first >= 0.9 * any;
  std::vector<LinePair> lines(static_cast<size_t>(m));
  for (int j = 0; j < m; ++j) lines[j] = pair_line(std::move(all[j]), req, trust_facing);

  std::vector<bool> filled(static_cast<size_t>(m), false);
  const int max_run = std::max(0, static_cast<int>(std::floor(req.max_hole_deg / 360.0 * m)));
  if (!fill_short_gaps(lines, filled, max_run)) {
    fail_where(lines, LineResult::kNoHit, "cylinder_outside_skull",
               "the cylinder wall does not meet the skull (or meets a hole in its outer surface)");
    fail_where(
        lines, LineResult::kNoInner, "no_inner_surface",
        "no inner skull surface was found within the cylinder depth (is the mesh outer-only?)");
    fail_where(lines, LineResult::kBadThickness, "implausible_thickness",
               "bone thickness outside [" + fmt_number(req.min_thickness_mm) + ", " +
                   fmt_number(req.max_thickness_mm) + "] mm");
    throw PlanError("contour_failed", "no valid contour on any wall line");
  }
  Contours c;
  for (int j = 0; j < m; ++j) {
    const double phi = walls.phi(j);
    const double inner_z = lines[j].inner_z + req.dura_margin_mm;
    c.outer.push_back({phi, req.radius_mm, lines[j].outer_z,
                       frame.point(phi, req.radius_mm, lines[j].outer_z), filled[j]});
    c.inner.push_back(
        {phi, req.radius_mm, inner_z, frame.point(phi, req.radius_mm, inner_z), filled[j]});
  }
  return c;
}

}  // namespace cranio::planning
