// Completion by sensing — the extension of Algorithm 2 where the paper stops (docs/execution.md).
// After T_main the executor keeps going round the contour (T_mod, or T_aux while no breakthrough
// has been sensed) and listens per arc: an arc where force or sound still shows the cutter in
// bone is taken a small step deeper on the next pass; an arc that is quiet stays where it is.
// The flap is declared free only after a whole loop with no contact anywhere.
//
// Why it cannot go deeper than the bone: an arc only goes deeper after a full pass in which it
// was heard cutting (bone is still there); each step (0.15 mm) is well under an inner table's
// thickness, so at most one step can pass the bone's underside before the next pass hears
// nothing there; a step by the ring's estimate of the bone left is at most half of what the
// estimate says is left (exact only as far as the spindle's calibration is); every arc's extra
// depth is capped (ring_depth_mm below the lower of T_mod and T_aux), and the control loop's depth
// guard bounds every target independently of all this.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

#include "execution/contour_angle.h"

namespace cranio::execution {

// Force and sound against their levels in air, learned during the approach (the spindle runs,
// nothing is touched). Robust statistics (median, MAD) over the first air_cycles: the last
// approach cycles may already touch the bone at T_main's start, and one such spike in a mean
// and sd raised the threshold above the cutting force itself (measured: no contact heard in a
// whole craniotomy at 4 N). The force bias drifts (≈ 0.05 N/√s in the simulator, as real F/T
// sensors do), so the force threshold keeps a margin above the noise.
struct ContactParams {
  double force_margin_n = 1.0;   // contact if mean |F| > air median + max(margin, k·σ) …
  double force_sd_factor = 5.0;  // σ = 1.4826 · MAD
  double sound_ratio = 2.0;      // … or sound RMS > ratio × the idle spindle's median
  int air_cycles = 30;           // cycles of air needed before the levels count (≤ kMaxAir)
};

class ContactSensor {
 public:
  static constexpr int kMaxAir = 64;
  explicit ContactSensor(const ContactParams& p = {}) : p_(p) {}
  void reset();
  // Ignored once ready(): the levels are those of the first air_cycles finite samples.
  void learn_air(double force_n, double sound_rms);
  bool ready() const { return ready_; }
  // False until ready(): without an air level nothing counts as contact.
  bool in_contact(double force_n, double sound_rms) const;
  double force_limit_n() const { return force_limit_n_; }

 private:
  ContactParams p_;
  int n_ = 0;
  bool ready_ = false;
  std::array<double, kMaxAir> force_{}, sound_{};
  double force_limit_n_ = 0, sound_limit_ = 0;
};

// The thin-plate ring: the spindle's resonance harmonic rises as the bone under the cutter
// thins, and is gone where that bone is cut through (docs/simulator.md). Cutting load raises
// every harmonic alike, so the ring is the resonance harmonic's excess over what the harmonic
// below it predicts, with their ratio learned in air during the approach (like the contact
// levels, medians of the first air_cycles). Heard means bone is under the tool: what
// completion by sensing deepens on, and the gate's evidence of thin bone.
class RingSensor {
 public:
  static constexpr int kMaxAir = ContactSensor::kMaxAir;
  // Heard when the excess is above excess_fraction × the resonance harmonic's air level and
  // 5 σ of the excess in air.
  explicit RingSensor(double excess_fraction = 0.6, int air_cycles = 30)
      : excess_fraction_(excess_fraction), air_cycles_(air_cycles) {}
  void reset();
  // Ignored once ready(), or for a silent reference.
  void learn_air(double ring_amplitude, double reference_amplitude);
  bool ready() const { return ready_; }
  double excess(double ring_amplitude, double reference_amplitude) const {
    return ring_amplitude - ratio_ * reference_amplitude;
  }
  // One cycle: the excess, clipped at twice the limit, smoothed over ~0.1 s (cutting's
  // broadband noise makes a single cycle's excess scatter by ~2/3 of the limit at 5 N; the
  // ring itself changes as slowly as the bone thins). True while it is above the limit.
  bool update(double ring_amplitude, double reference_amplitude, double dt_s);
  bool heard() const { return ready_ && smoothed_ > limit_; }
  // The same smoothing unclipped, above kLoud × the limit: the ring of thin bone (≲ 2.4 mm
  // under the cutter in the simulator), not the flicker of 3–3.5 mm at the limit.
  static constexpr double kLoud = 4.0;
  bool loud() const { return ready_ && loudness_ > kLoud * limit_; }
  // The bone left under the ball's lowest point the ring says, by the spindle's calibration:
  // the ring's excess is gain_at_0 × the harmonic's idle level at no bone and falls as
  // exp(−remaining / decay_mm). Infinite while not heard (no ring: no estimate). A louder
  // ring than calibrated (room noise adds to it) reads as less bone: the safe side.
  double remaining_mm(double gain_at_0, double decay_mm) const;
  double limit() const { return limit_; }
  double ratio() const { return ratio_; }

 private:
  double excess_fraction_;
  int air_cycles_;
  int n_ = 0;
  bool ready_ = false;
  std::array<double, kMaxAir> ring_{}, reference_{};
  double ratio_ = 0, limit_ = 0, smoothed_ = 0, loudness_ = 0, ring_air_ = 0;
};

// The contour in arcs, each with the depth it has been taken below the base path, and what the
// current pass heard there.
class ArcMap {
 public:
  static constexpr int kArcs = 24;  // 15° each

  // The window's centre, a unit axis n (out of the skull) and any unit u ⟂ n.
  void reset(const Eigen::Vector3d& centre_mm, const Eigen::Vector3d& n, const Eigen::Vector3d& u);
  int arc_of(const Eigen::Vector3d& p_mm) const;
  // The extra depth at p, blended linearly between arc centres (no step in the path).
  double offset_at(const Eigen::Vector3d& p_mm) const;
  // remaining_mm: this cycle's estimate of the bone under the tool, if any (the arc keeps the
  // pass's smallest). `seam`: the loop's end, where the ball comes back over what it cut at
  // the pass's start at the same depth and hears nothing — not counted where the arc was
  // heard earlier in the pass (a seam arc read as silent never deepened).
  void hear(const Eigen::Vector3d& p_mm, bool contact,
            double remaining_mm = std::numeric_limits<double>::infinity(), bool seam = false);
  // Ends a pass: every arc heard cutting in at least `min_fraction` of its cycles goes `step`
  // deeper, up to its cap (`cap_mm`, or the arc's own when set_caps gave one below it).
  // Returns how many arcs were cutting; `capped` how many of them could not go deeper.
  int end_pass(double min_fraction, double step_mm, double cap_mm, int* capped);
  // The same with the new depth of each cutting arc decided by `deeper(arc, offset_mm,
  // thinnest_mm, cap_mm)` (the arc's depth so far, the pass's smallest estimate, its own cap):
  // an arc whose depth does not grow counts as capped.
  template <class Deeper>
  int end_pass_by(double min_fraction, Deeper deeper, int* capped);
  // Per-arc limits on the depth below the base path (reset() clears them: no limit).
  void set_caps(const std::array<double, kArcs>& cap_mm) { cap_mm_ = cap_mm; }
  void lower_caps(const std::array<double, kArcs>& cap_mm) {
    for (size_t a = 0; a < cap_mm_.size(); ++a) cap_mm_[a] = std::min(cap_mm_[a], cap_mm[a]);
  }
  const ContourAngle& frame() const { return frame_; }
  bool quiet(const Eigen::Vector3d& p_mm) const;  // its arc was not cutting last pass
  double max_offset_mm() const;
  const std::array<double, kArcs>& offsets_mm() const { return offset_mm_; }

 private:
  ContourAngle frame_;
  std::array<double, kArcs> offset_mm_{};
  std::array<double, kArcs> cap_mm_{};  // filled with +inf by reset()
  std::array<int, kArcs> contact_{}, cycles_{};
  std::array<bool, kArcs> cutting_{};
  std::array<bool, kArcs> heard_before_seam_{};  // this pass, before its seam
  std::array<double, kArcs> thinnest_mm_{};      // this pass's smallest estimate (+inf: none)
};

template <class Deeper>
int ArcMap::end_pass_by(double min_fraction, Deeper deeper, int* capped) {
  int cutting = 0;
  *capped = 0;
  for (size_t a = 0; a < size_t(kArcs); ++a) {
    cutting_[a] = cycles_[a] > 0 && contact_[a] >= min_fraction * cycles_[a];
    if (cutting_[a]) {
      ++cutting;
      const double next = deeper(int(a), offset_mm_[a], thinnest_mm_[a], cap_mm_[a]);
      if (next > offset_mm_[a] + 1e-9)
        offset_mm_[a] = next;
      else
        ++*capped;
    }
    contact_[a] = cycles_[a] = 0;
    thinnest_mm_[a] = std::numeric_limits<double>::infinity();
    heard_before_seam_[a] = false;
  }
  return cutting;
}

}  // namespace cranio::execution
