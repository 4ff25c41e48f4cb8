// The closed-loop strategies behind the executor plugins, one control cycle per step():
//   projection — Algorithm 2: T_main at v_set, v_safe from ξ_safe on; perception every cycle;
//                at breakthrough latch the TCP position, project it on T_aux along n̂ (eq. 6)
//                and follow T_mod = T_aux + δ at v_safe from the projected point round the loop;
//                then — the extension where the paper stops — completion by sensing
//                (completion.h): more loops on T_mod, each arc still heard cutting a small step
//                deeper (a local δ(φ)), until a whole loop hears no bone; then retract.
//   stop       — the prior art: stop at breakthrough and retract.
// Both keep watching past T_main: if it ends without a breakthrough (the bone is thicker than
// planned) they go round T_aux the same way, arcs still cutting going deeper, at v_safe, until
// perception reports the breakthrough (then as above) or the extra depth is used up (retract,
// no guess). Without force/sound in the input (a host that does not send them) the passes fall
// back to uniform steps of extra_step_mm.
//   open_loop  — T_main then T_aux with no perception (the paper's failing case).
//
// No declaration without bone: a breakthrough from perception counts only after sustained
// contact (gate_contact_s of cutting heard) and evidence of the inner table (perception in the
// inner cortical state, or ξ ≥ gate_xi); before that it is refused by construction, and the
// executor asks the host to re-arm perception (rearm_perception): a lock held until the gate
// opened was taken there, with 2–6 mm of bone still under the tip (docs/execution.md).
// Trajectories come in the model frame and are mapped with T_base_model (= T_reg) at load.
// step() allocates nothing; it throws std::invalid_argument for a non-finite measured pose.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "execution/completion.h"
#include "execution/groove_floor.h"
#include "execution/path.h"
#include "execution/projection.h"

namespace cranio::execution {

enum class Strategy { kProjection, kStop, kOpenLoop };
enum class Phase { kIdle = 0, kMain = 1, kResidual = 2, kRetract = 3, kDone = 4 };

struct ExecutorParams {
  double v_set_mm_s = 2.0;  // [C] the paper's feeds
  double v_safe_mm_s = 1.0;
  double xi_safe = 0.9;
  double accel_mm_s2 = 2.0;  // the feed changes at most this fast: the "smooth" reduction
  double retract_mm = 10;    // along +n̂, out of the skull
  double retract_mm_s = 5;
  double approach_mm_s = 10;  // from wherever the tool is to T_main's first point (phase idle)
  // How far below T_aux the search passes may go when T_main ended without a breakthrough:
  // the bone may be thicker than planned by the CT's error (±1 mm) plus the registration's
  // along n̂ (≤ 2 mm, less in practice); perception's breakthrough ends the search.
  double extra_depth_mm = 2.5;
  // How far below T_mod completion by sensing may take an arc. T_mod meets the inner surface
  // where the bone broke through first (the thinnest place), so below it lies at most the
  // unevenness of the underside round the contour. 0.35 = DESIGN's 0.5 mm injury depth less
  // the latch's own overshoot (≤ 0.15 mm: T_mod starts at the measured tip after the
  // detection latency), so a perception that never says "through" again cannot turn the
  // breakthrough point into an injury by these passes.
  double completion_depth_mm = 0.35;
  double extra_step_mm = 0.25;  // uniform step when nothing is sensed
  // The commanded tool orientation turns at most this fast (the spiral itself turns at v/R:
  // 29°/s at 2 mm/s on R = 4 mm): a step between paths is followed over a few cycles instead
  // of in one; the loop's monitor trips at 90°/s.
  double max_turn_deg_s = 60;
  // Completion by sensing (completion.h). After the breakthrough an arc is taken deeper where
  // perception's per-cycle through-signal (through_p, not the filter's locked state) did not
  // say the tip was past the bone. Contact cannot tell: a ball cutter cuts the kerf's walls for
  // ~2 mm past the bone, and a thin last shell is not heard. Off by default until the shipped
  // network's through-signal is as safe as the truth's (docs/execution.md has the figures).
  double sensed_completion = 0;
  double completion_step_mm = 0.15;  // an arc still cutting goes this much deeper per pass
  double completion_fraction = 0.2;  // … when at least this share of its cycles was not through
  double through_threshold = 0.5;    // through_p at or above this: the tip is past the bone here
  int max_passes = 14;               // loops after T_main, all told
  // The thin-plate ring (ExecutorInput::ring_amplitude, RingSensor) when the host sends it:
  // heard (its excess over the reference harmonic above ring_excess × its air level), it is
  // the per-arc evidence of bone under the tool for completion by sensing (an arc may then go
  // ring_depth_mm below T_mod, one completion_step_mm per loop, only while it rings), and the
  // gate's evidence of thin bone on T_main up to ξ = gate_ring_xi: a call counts only within
  // gate_ring_s of a ring.
  double ring_excess = 0.6;
  // Completion by sensing on the ring when the host sends it. On by default since 2026-12-25,
  // with the plan's ball clearance and the ring trusted only where the plan did not raise the
  // ball for its side (ring_trust_clearance_mm): on the ten skulls it had injured 5/100 on (the
  // ball's side over an underside sloping across the groove) it freed 42/50 with 1 injury
  // against 24/50 and 1 with it off (docs/execution.md).
  double ring_completion = 1;
  double ring_depth_mm = 1.5;
  double ring_fraction = 0.9;  // an arc rings in at least this share of its cycles: deeper
  double gate_ring_s = 2.0;    // 0: no ring gate
  double gate_ring_xi = 0.9;
  // The gate's ring must have been loud (RingSensor::loud: ≲ 2.4 mm of bone under the ball),
  // not only heard: the flicker of 2.5–3.5 mm at the limit let calls through that left
  // 2.4–3.4 mm (the blind seeds 900029, 890025), where the ring's estimate has nothing to
  // follow (a true breakthrough always comes after a loud ring: its last 2 mm ring loud).
  // On by default since 2026-12-25 (session 15): on the blind seeds 910000–910099 it freed
  // 97/100 against 94/100, no trial worse, no injury (docs/execution.md).
  double gate_ring_loud = 1;
  // On a skull that has rung, a call waits for the ring of thin bone to stop under a cutter
  // that is cutting: while it rings, bone is still there (the network calls on the ring of the
  // last tenths, sometimes of 2–3 mm); silence with no cutting (a pass over a groove already
  // cut) or after a faint ring (3–3.5 mm of bone, at the limit) says nothing. The lock is kept,
  // not released; the breakthrough is latched the first cycle the ring is gone, in contact,
  // within kLoudWindowS of a loud ring (on the search passes also after 1 s of cutting in
  // silence). Off by default: on ten new skulls it injured 5 of 100 — where the underside
  // slopes across the groove the ball's side is in the dura while its lowest point still
  // rings, and the held spiral (or T_mod from the later, deeper latch) goes on down
  // (docs/execution.md).
  double hold_while_ring = 0;
  // Completion by the ring trusts the ring only on arcs of T_mod whose planned ball clearance
  // (PathPoint::clearance_mm) is at most this: elsewhere the tangent ball still rings over the
  // bone under its lowest point when its side is already through, and the arc follows the
  // ring's fine steps no deeper than completion_depth_mm (the estimate below may take it on,
  // to its clearance). Paths from a planner without clearances (all 0) trust every arc.
  double ring_trust_clearance_mm = 0.15;
  // Completion by the ring's estimate of the bone left (RingSensor::remaining_mm): an arc that
  // rings takes a step of half that estimate (less its planned clearance where the plan raised
  // the ball for its side), up to ring_max_step_mm, when that is more than the fine step —
  // past the untrusted arcs' completion_depth_mm too, and down to ring_depth_mm below the lower
  // of T_mod and T_aux: a call with 1–2.5 mm of bone still under the tool otherwise leaves it
  // there (the blind seeds' failures, docs/execution.md). The calibration is the spindle's:
  // the simulator's resonance (0.25 at no bone, 0.8 mm decay, over the idle harmonic's 0.005).
  // A gain off by a factor k shifts every estimate by ring_decay_mm · ln k (0.32 mm at 1.5×)
  // rather than scaling it, so near the bottom the halving does not absorb it: the numbers
  // must be the spindle's own (cranio-ring-calibrate on plates of known thickness).
  // On by default since 2026-12-25 (session 15): on the ten diagnosed skulls it freed 47/50
  // against 42/50 with the same one injury (docs/execution.md has the blind figures).
  double ring_estimate = 1;
  double ring_gain_at_0 = 50;
  double ring_decay_mm = 0.8;
  double ring_max_step_mm = 0.5;
  double ring_side_through_mm = 0.1;
  // T_mod follows the groove T_main already cut where that is deeper (GrooveFloor; less 0.1 mm,
  // and a fine step into the bone that rang under it): T_mod is T_aux moved by one δ, and
  // where the plan's bone is thinner than at the call T_main had gone deeper than that — the
  // ball passed over its own groove's floor cutting nothing, in silence, which reads as
  // "through", and the shell under it stayed (the diagnosed 890032: 0.6 mm; docs/execution.md).
  // And up, where T_mod would cut more than a fine step past the bone the ring heard under
  // that floor (930041/930046 with the truth: the paper's T_mod 0.5–0.6 mm into the dura).
  // On by default since 2026-12-25 (session 16).
  double groove_floor = 1;
  double gate_contact_s = 1.0;  // cutting heard before a breakthrough may count
  double gate_xi = 0.6;         // … or inner-table evidence from the progress
  nlohmann::json to_json() const;
  // Throws std::invalid_argument naming the key.
  static ExecutorParams from_json(const nlohmann::json& j);
};

struct ExecutorInput {
  double dt_s = 0.01;
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();  // measured
  std::optional<int> perception_state;                           // s_t, or none without perception
  // This cycle's own evidence that the tool tip is past the bone: the network's O_t[4] before
  // the filter (the ABF locks at breakthrough and then reports 4 everywhere). Absent: s_t == 4.
  std::optional<double> through_p;
  // This cycle's mean |F| (N) and sound RMS (full scale), when the host sends them.
  std::optional<double> force_n, sound_rms;
  // This cycle's amplitude of the spindle's resonance harmonic (full scale), when the host
  // sends it (perception::tone_amplitude).
  // The resonance harmonic's and the harmonic below it (the reference for the load), when the
  // host sends them (perception::tone_amplitude); both or neither.
  std::optional<double> ring_amplitude, ring_reference_amplitude;
};

// Perception's own evidence this cycle that the tip is past the bone: through_p at or above
// the threshold, or s_t == 4 from a perception without it. A NaN through_p is not through.
inline bool says_through(const ExecutorInput& in, double threshold) {
  return in.through_p ? *in.through_p >= threshold
                      : in.perception_state && *in.perception_state == 4;
}

struct ExecutorOutput {
  Phase phase = Phase::kIdle;
  Eigen::Isometry3d T_base_target = Eigen::Isometry3d::Identity();
  double feed_mm_s = 0;
  double xi = 0;  // along T_main
  bool breakthrough = false;
  Eigen::Vector3d delta_mm = Eigen::Vector3d::Zero();
  int pass = 0;                  // the loop after T_main (1 = T_mod or the first T_aux)
  bool contact = false;          // bone heard this cycle
  bool ring = false;             // the thin-plate ring heard this cycle
  bool sensed_free = false;      // a whole loop heard no bone: the flap is free
  double arc_offset_max_mm = 0;  // the deepest arc below the base path
  // Perception said "through" while the gate was closed: the host releases its lock before the
  // next cycle (a perception that cannot is asked again each cycle; its lock then counts once
  // the gate opens, as before re-arming existed).
  bool rearm_perception = false;
  int refused_calls = 0;  // locks refused so far (each counted once)
};

class ClosedLoopExecutor {
 public:
  explicit ClosedLoopExecutor(Strategy strategy) : strategy_(strategy) {}

  // main/aux in the base frame already; n_base: the window axis (out of the skull), base frame.
  void load(Path main, Path aux, const Eigen::Vector3d& n_base, const ExecutorParams& params);
  bool loaded() const { return !main_.empty(); }
  void step(const ExecutorInput& in, ExecutorOutput* out);

  Strategy strategy() const { return strategy_; }
  // The deepest any target of this run may go below T_aux along n̂ (T_mod's arcs reach at
  // most ring_depth_mm below the lower of T_mod and T_aux, within this).
  double max_depth_below_aux_mm() const;
  double max_feed_mm_s() const;
  const Path& t_mod() const { return mod_; }
  const std::optional<Projection>& projection() const { return projection_; }
  const Eigen::Vector3d& p_breakthrough_mm() const { return p_breakthrough_; }
  const ArcMap& arcs() const { return arcs_; }

 private:
  void approach(const ExecutorInput& in, double dt, ExecutorOutput* out);
  void main_step(const ExecutorInput& in, bool reported, double dt);
  void latch_breakthrough(const ExecutorInput& in);
  void start_passes(const Path& base, double start_s);
  void reset_arcs(const Path& base);
  void limit_untrusted_arcs(const Path& base);
  void follow_groove_floor();
  void pass_step(const ExecutorInput& in, double dt);
  void end_pass();
  void start_retract(const Eigen::Isometry3d& from);
  double ramp(double target, double dt);
  void limit_turn(double dt);
  void limit_move(double dt);
  // The feed at which the tool frame turns no faster than max_turn_deg_s at s on `path`.
  double turn_capped(double feed_mm_s, const Path& path, double s_mm) const;
  bool gate_open() const;
  bool by_arcs_now() const;      // completion by sensing: perception in, and switched on
  bool by_estimate_now() const;  // … its steps after the breakthrough by the ring's estimate
  bool ring_gate_open() const;

  Strategy strategy_;
  ExecutorParams p_;
  Path main_, aux_, mod_;
  Eigen::Vector3d n_ = Eigen::Vector3d::UnitZ();
  Phase phase_ = Phase::kIdle;
  double s_ = 0, feed_ = 0, retracted_ = 0;
  size_t hint_ = 0;
  bool breakthrough_ = false;
  Eigen::Vector3d p_breakthrough_ = Eigen::Vector3d::Zero();
  std::optional<Projection> projection_;
  double up_mm_ = 0;          // T_mod above T_aux along n̂ (0 when below)
  double ring_floor_mm_ = 0;  // the deepest the ring's arcs go below T_mod (latch_breakthrough)
  double lower_max_mm_ = 0;   // the most follow_groove_floor lowers T_mod
  std::array<double, ArcMap::kArcs> arc_floor_mm_{};  // ring_floor_mm_ less the arc's lowering
  // Per arc of T_mod the ball clearance the plan gave it and its neighbours (0 where trusted).
  std::array<double, ArcMap::kArcs> keep_mm_{};
  double deeper_by_ring(double offset_mm, double thinnest_mm, double keep_mm, double arc_cap_mm,
                        double floor_mm) const;
  // The bone the ball's lowest point keeps on an arc whose planned clearance is keep_mm: its
  // side just through (0 where the plan did not raise the ball).
  double side_keep_mm(double keep_mm) const {
    return std::max(0.0, keep_mm - p_.ring_side_through_mm);
  }
  static constexpr double kMinStepMm = 0.05;  // a smaller step is not worth a loop
  static constexpr double kSettleS = 0.3;     // the ring's smoothing (0.1 s) three times
  static constexpr double kSeamMm = 2.0;      // a loop's end heard over its start: a burr's radius
  double settled_s_ = 0;                      // the passes' depth has held this long
  Eigen::Isometry3d retract_from_ = Eigen::Isometry3d::Identity(),
                    target_ = Eigen::Isometry3d::Identity();
  // The passes after T_main: round `base_` (T_aux, or T_mod once latched) from pass_start_.
  const Path* base_ = nullptr;
  double pass_start_ = 0, pass_s_ = 0;
  double offset_mm_ = 0;  // the extra depth applied now, following the arcs' at kPlungeMmS
  static constexpr double kPlungeMmS = 1.0;
  static constexpr double kAirClearanceMm = 2.0;  // air levels only this far from T_main's start
  int pass_ = 0;
  bool sensed_ = false, sensed_free_ = false, contact_ = false;
  bool perceives_ = false;  // the run's first cycle after the approach had perception
  ArcMap arcs_;
  GrooveFloor floor_;
  static constexpr double kFloorMarginMm = 0.1;  // the tool's tilt and servo lag between passes
  static constexpr double kFloorSlope = 0.5;     // mm of T_mod's lowering per mm along it
  std::vector<double> lower_mm_;                 // per point of T_mod (sized by load)
  ContactSensor contact_sensor_;
  RingSensor ring_sensor_;
  bool ring_ = false;
  double since_ring_s_ = 1e9;    // since the ring was last heard
  double since_loud_s_ = 1e9;    // since it was last loud (RingSensor::loud)
  double silent_cutting_s_ = 0;  // cutting heard without a ring, this long without a break
  static constexpr double kLoudWindowS = 0.3;
  bool held_by_ring() const;
  double contact_s_ = 0;  // cutting heard so far (the gate)
  bool rearm_ = false;    // asked last cycle
  int refused_calls_ = 0;
  int inner_cycles_ = 0;  // perception in the inner cortical state (the gate)
  bool approached_ = false, approach_started_ = false;
  double approach_s_ = 0, approach_len_ = 0;
  Eigen::Isometry3d approach_from_ = Eigen::Isometry3d::Identity();
  Eigen::Quaterniond last_q_ = Eigen::Quaterniond::Identity();
  bool have_last_q_ = false;
  Eigen::Vector3d last_p_ = Eigen::Vector3d::Zero();
  bool have_last_p_ = false;
};

// "projection", "stop", "open_loop"; throws std::invalid_argument otherwise.
Strategy strategy_from_string(const std::string& s);
std::string to_string(Strategy s);

}  // namespace cranio::execution
