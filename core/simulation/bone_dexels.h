// Ground-truth bone for the milling simulator: a dexel model (a grid of parallel lines, each
// holding the bone along it as intervals) over the window region, with the three layers.
//
// Why dexels: removal by a ball is exact along each line (an interval subtraction), so the
// residual thickness under the groove is resolved to floating-point precision in depth and to
// the grid spacing sideways (0.1 mm default, fine for the 4 mm ball whose side walls are
// steep). One step touches only the lines under the ball: O((r/h)²) work, no allocation.
//
// Frame (mm): the grid lies in the plane through `origin` spanned by a, b; lines run along c
// (pointing out of the skull, like the plan's n̂). Depth z is measured along c from origin.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

namespace cranio::simulation {

// Material kinds, in the paper's state order (0 air … 3 inner cortical).
enum class Layer : int { kAir = 0, kOuterCortical = 1, kCancellous = 2, kInnerCortical = 3 };

// Along one line, from the skull surface inwards: z_outer > z_outer_table > z_inner_table >
// z_inner. Below z_inner is the dura.
struct Column {
  float z_outer, z_outer_table, z_inner_table, z_inner;
  bool bone = false;  // false: the line misses the skull
};

struct DexelGridSpec {
  Eigen::Vector3d origin_mm;
  Eigen::Vector3d a, b, c;  // orthonormal, c out of the skull
  double half_width_mm = 16.0;
  double spacing_mm = 0.1;
};

// Density of bone (g/cm³) at a point of a layer. An interface, not std::function, so that a
// removal step in the control thread never allocates.
class DensityField {
 public:
  virtual ~DensityField() = default;
  virtual double at(const Eigen::Vector3d& p_mm, Layer layer) const = 0;
  // The layer's density where it is the same everywhere (a phantom's cortical tables), else
  // NaN: removal then skips the lookup, which is most of its cost.
  virtual double uniform_g_cm3(Layer) const { return std::numeric_limits<double>::quiet_NaN(); }
};

// What one removal step did.
struct Engagement {
  double removed_mm3 = 0;
  std::array<double, 4> removed_by_layer_mm3{};  // index = Layer
  double contact_area_mm2 = 0;    // projected area (⟂ c) of lines the ball cut into
  double mean_density_g_cm3 = 0;  // removed-volume weighted
  bool exposed_dura = false;      // some line's bone was cut through its inner surface this step
  double max_penetration_mm = 0;  // how far the ball's lowest point went below z_inner
};

class BoneDexels {
 public:
  static constexpr int kMaxIntervals = 4;  // per line; a ball removes one interval at a time

  // `column_at(p)` gives the layers along the line through grid point p (any point on the
  // line, in the grid plane); used once per line at construction.
  BoneDexels(const DexelGridSpec& spec,
             const std::function<Column(const Eigen::Vector3d&)>& column_at);

  // Removes the part of a ball (centre in mm, radius in mm) that overlaps bone. Allocation-free.
  // A line holds at most kMaxIntervals pieces; a ball always cuts from one side in milling, so
  // a split beyond that is not seen in practice — if it happened, the highest piece would be
  // dropped without being counted as removed (both paths alike).
  Engagement remove_ball(const Eigen::Vector3d& centre_mm, double radius_mm,
                         const DensityField& density);

  // The reference path is the code before the 2026-12-18 speed-up: every line under the ball
  // visited the slow way, the density evaluated at each removed piece's midpoint. The default
  // skips lines the ball provably cannot touch (the same cut, bit for bit) and samples the
  // density at the centre of kDensityCellMm cells along each line, once per cell and layer
  // (a sliver cut on one line in consecutive substeps mostly falls in the same cell).
  static constexpr double kDensityCellMm = 0.02;
  void set_reference_path(bool on) { reference_ = on; }

  // Bone left on the line through p (sum of its intervals), and the layer at a point.
  double remaining_mm(const Eigen::Vector3d& p_mm) const;
  Layer layer_at(const Eigen::Vector3d& p_mm) const;
  // The layer the point was in before any removal (the truth label of a tool tip there).
  Layer original_layer_at(const Eigen::Vector3d& p_mm) const;
  const Column* column(const Eigen::Vector3d& p_mm) const;
  double original_thickness_mm(const Eigen::Vector3d& p_mm) const;
  // Deepest point reached below the inner surface, over all removals so far (mm, ≥ 0).
  double max_penetration_mm() const { return max_penetration_mm_; }
  bool dura_exposed() const { return dura_exposed_; }
  double total_removed_mm3() const { return total_removed_mm3_; }
  const DexelGridSpec& spec() const { return spec_; }
  int lines_per_side() const { return n_; }

 private:
  struct Interval {
    float lo, hi;
  };
  struct Line {
    Column col;
    uint8_t count = 0;
    // The density last sampled on this line: its depth cell and layer (cell −1: none yet).
    uint8_t rho_layer = 0;
    int32_t rho_cell = -1;
    double rho = 0;
    std::array<Interval, kMaxIntervals> iv;
  };
  double density_on_line(Line& line, double x, double y, double z_mm, Layer layer,
                         const DensityField& density) const;
  // Per line, what decides whether a ball can touch it, kept apart from the intervals so the
  // scan over the lines under the ball stays in cache and vectorises: the highest bone left
  // (−∞ when none) and the inner surface (−∞ for a line that misses the skull).
  // What one remove_ball call needs throughout: the density, its uniform layers, the sums.
  struct Cut {
    const DensityField& density;
    std::array<double, 4> uniform_g_cm3;  // by Layer, NaN where it varies
    double cell_mm2;
    bool reference;  // reference_, in a local: a store into a line could alias the member
    Engagement e;
    double mass = 0;
  };
  void add_piece(Line& line, float a, float b, double x, double y, Cut* cut);
  void account(Line& line, float a, float b, double x, double y, Cut* cut);
  void cut_line(size_t k, double x, double y, double cz, double room_mm2, Cut* cut);
  bool index_of(const Eigen::Vector3d& p, int* i, int* j) const;
  Eigen::Vector3d line_point(int i, int j) const;
  static Layer layer_of(const Column& c, double z);

  DexelGridSpec spec_;
  int n_ = 0;
  std::vector<Line> lines_;
  std::vector<float> top_, z_inner_;
  const DensityField* cached_density_ = nullptr;  // whose values the lines' rho hold
  bool reference_ = false;
  double max_penetration_mm_ = 0;
  bool dura_exposed_ = false;
  double total_removed_mm3_ = 0;
};

}  // namespace cranio::simulation
