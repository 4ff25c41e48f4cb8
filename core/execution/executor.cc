#include "execution/executor.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cranio::execution {

Strategy strategy_from_string(const std::string& s) {
  if (s == "projection") return Strategy::kProjection;
  if (s == "stop") return Strategy::kStop;
  if (s == "open_loop") return Strategy::kOpenLoop;
  throw std::invalid_argument("strategy must be 'projection', 'stop' or 'open_loop', not '" + s +
                              "'");
}

std::string to_string(Strategy s) {
  switch (s) {
    case Strategy::kProjection:
      return "projection";
    case Strategy::kStop:
      return "stop";
    case Strategy::kOpenLoop:
      return "open_loop";
  }
  return "?";
}

nlohmann::json ExecutorParams::to_json() const {
  return {{"v_set_mm_s", v_set_mm_s}, {"v_safe_mm_s", v_safe_mm_s},
          {"xi_safe", xi_safe},       {"accel_mm_s2", accel_mm_s2},
          {"retract_mm", retract_mm}, {"retract_mm_s", retract_mm_s}};
}

ExecutorParams ExecutorParams::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("executor parameters must be a JSON object");
  ExecutorParams p;
  for (const auto& [key, value] : j.items()) {
    double* field = key == "v_set_mm_s"                ? &p.v_set_mm_s
                    : key == "v_safe_mm_s"             ? &p.v_safe_mm_s
                    : key == "xi_safe"                 ? &p.xi_safe
                    : key == "accel_mm_s2"             ? &p.accel_mm_s2
                    : key == "retract_mm"              ? &p.retract_mm
                    : key == "retract_mm_s"            ? &p.retract_mm_s
                    : key == "extra_depth_mm"          ? &p.extra_depth_mm
                    : key == "completion_depth_mm"     ? &p.completion_depth_mm
                    : key == "extra_step_mm"           ? &p.extra_step_mm
                    : key == "approach_mm_s"           ? &p.approach_mm_s
                    : key == "max_turn_deg_s"          ? &p.max_turn_deg_s
                    : key == "completion_step_mm"      ? &p.completion_step_mm
                    : key == "completion_fraction"     ? &p.completion_fraction
                    : key == "through_threshold"       ? &p.through_threshold
                    : key == "gate_contact_s"          ? &p.gate_contact_s
                    : key == "gate_xi"                 ? &p.gate_xi
                    : key == "sensed_completion"       ? &p.sensed_completion
                    : key == "ring_completion"         ? &p.ring_completion
                    : key == "ring_excess"             ? &p.ring_excess
                    : key == "ring_depth_mm"           ? &p.ring_depth_mm
                    : key == "ring_fraction"           ? &p.ring_fraction
                    : key == "gate_ring_s"             ? &p.gate_ring_s
                    : key == "gate_ring_xi"            ? &p.gate_ring_xi
                    : key == "gate_ring_loud"          ? &p.gate_ring_loud
                    : key == "ring_estimate"           ? &p.ring_estimate
                    : key == "ring_gain_at_0"          ? &p.ring_gain_at_0
                    : key == "ring_decay_mm"           ? &p.ring_decay_mm
                    : key == "ring_max_step_mm"        ? &p.ring_max_step_mm
                    : key == "ring_side_through_mm"    ? &p.ring_side_through_mm
                    : key == "groove_floor"            ? &p.groove_floor
                    : key == "hold_while_ring"         ? &p.hold_while_ring
                    : key == "ring_trust_clearance_mm" ? &p.ring_trust_clearance_mm
                                                       : nullptr;
    if (key == "max_passes") {
      if (!value.is_number_integer() || value.get<int>() < 1 || value.get<int>() > 100)
        throw std::invalid_argument("executor.max_passes must be an integer in [1, 100]");
      p.max_passes = value.get<int>();
      continue;
    }
    if (!field) throw std::invalid_argument("executor." + key + " is not an executor parameter");
    if (!value.is_number()) throw std::invalid_argument("executor." + key + " must be a number");
    *field = value.get<double>();
  }
  auto positive = [](double v, double hi, const char* name) {
    if (!(v > 0 && v <= hi))
      throw std::invalid_argument(std::string("executor.") + name + " must be in (0, " +
                                  std::to_string(static_cast<int>(hi)) + "]");
  };
  positive(p.v_set_mm_s, 20, "v_set_mm_s");
  positive(p.v_safe_mm_s, 20, "v_safe_mm_s");
  positive(p.accel_mm_s2, 1000, "accel_mm_s2");
  positive(p.retract_mm, 100, "retract_mm");
  positive(p.retract_mm_s, 50, "retract_mm_s");
  if (!(p.extra_depth_mm >= 0 && p.extra_depth_mm <= 5))
    throw std::invalid_argument("executor.extra_depth_mm must be in [0, 5]");
  // Unless set, the completion cap follows a smaller search depth (0.35 mm is its default).
  if (!j.contains("completion_depth_mm"))
    p.completion_depth_mm = std::min(p.completion_depth_mm, p.extra_depth_mm);
  if (!(p.completion_depth_mm >= 0 && p.completion_depth_mm <= p.extra_depth_mm))
    throw std::invalid_argument("executor.completion_depth_mm must be in [0, extra_depth_mm]");
  positive(p.extra_step_mm, 5, "extra_step_mm");
  positive(p.approach_mm_s, 50, "approach_mm_s");
  positive(p.max_turn_deg_s, 360, "max_turn_deg_s");
  positive(p.completion_step_mm, 1, "completion_step_mm");
  positive(p.completion_fraction, 1, "completion_fraction");
  positive(p.through_threshold, 1, "through_threshold");
  if (!(p.gate_contact_s >= 0 && p.gate_contact_s <= 60))
    throw std::invalid_argument("executor.gate_contact_s must be in [0, 60]");
  if (!(p.gate_xi >= 0 && p.gate_xi <= 1))
    throw std::invalid_argument("executor.gate_xi must be in [0, 1]");
  positive(p.ring_excess, 100, "ring_excess");
  if (!j.contains("ring_depth_mm")) p.ring_depth_mm = std::min(p.ring_depth_mm, p.extra_depth_mm);
  if (!(p.ring_depth_mm >= 0 && p.ring_depth_mm <= p.extra_depth_mm))
    throw std::invalid_argument("executor.ring_depth_mm must be in [0, extra_depth_mm]");
  positive(p.ring_fraction, 1, "ring_fraction");
  if (!(p.ring_trust_clearance_mm >= 0 && p.ring_trust_clearance_mm <= 2))
    throw std::invalid_argument("executor.ring_trust_clearance_mm must be in [0, 2]");
  if (!(p.gate_ring_s >= 0 && p.gate_ring_s <= 60))
    throw std::invalid_argument("executor.gate_ring_s must be in [0, 60]");
  if (!(p.gate_ring_xi >= 0 && p.gate_ring_xi <= 1))
    throw std::invalid_argument("executor.gate_ring_xi must be in [0, 1]");
  if (p.ring_completion != 0 && p.ring_completion != 1)
    throw std::invalid_argument("executor.ring_completion must be 0 or 1");
  if (p.ring_estimate != 0 && p.ring_estimate != 1)
    throw std::invalid_argument("executor.ring_estimate must be 0 or 1");
  positive(p.ring_gain_at_0, 10000, "ring_gain_at_0");
  positive(p.ring_decay_mm, 5, "ring_decay_mm");
  positive(p.ring_max_step_mm, 1, "ring_max_step_mm");
  if (!(p.ring_side_through_mm >= 0 && p.ring_side_through_mm <= 0.3))
    throw std::invalid_argument("executor.ring_side_through_mm must be in [0, 0.3]");
  if (p.gate_ring_loud != 0 && p.gate_ring_loud != 1)
    throw std::invalid_argument("executor.gate_ring_loud must be 0 or 1");
  if (p.groove_floor != 0 && p.groove_floor != 1)
    throw std::invalid_argument("executor.groove_floor must be 0 or 1");
  if (p.hold_while_ring != 0 && p.hold_while_ring != 1)
    throw std::invalid_argument("executor.hold_while_ring must be 0 or 1");
  if (p.sensed_completion != 0 && p.sensed_completion != 1)
    throw std::invalid_argument("executor.sensed_completion must be 0 or 1");
  if (!(p.xi_safe >= 0 && p.xi_safe <= 1))
    throw std::invalid_argument("executor.xi_safe must be in [0, 1]");
  if (p.v_safe_mm_s > p.v_set_mm_s)
    throw std::invalid_argument("executor.v_safe_mm_s must not exceed v_set_mm_s");
  return p;
}

void ClosedLoopExecutor::load(Path main, Path aux, const Eigen::Vector3d& n_base,
                              const ExecutorParams& params) {
  if (main.empty()) throw std::invalid_argument("T_main is empty");
  if (aux.empty()) throw std::invalid_argument("T_aux is empty");
  if (!(std::abs(n_base.norm() - 1) < 1e-6)) throw std::invalid_argument("n̂ must be a unit vector");
  main_ = std::move(main);
  aux_ = std::move(aux);
  mod_ = aux_;  // T_mod's storage, so that the breakthrough cycle does not allocate
  lower_mm_.assign(aux_.points().size(), 0.0);
  n_ = n_base;
  p_ = params;
  phase_ = Phase::kMain;
  s_ = feed_ = retracted_ = 0;
  hint_ = 0;
  breakthrough_ = sensed_free_ = contact_ = sensed_ = perceives_ = false;
  projection_.reset();
  up_mm_ = ring_floor_mm_ = lower_max_mm_ = 0;
  arc_floor_mm_.fill(0);
  settled_s_ = 0;
  keep_mm_.fill(0);
  base_ = nullptr;
  pass_ = 0;
  pass_start_ = pass_s_ = 0;
  contact_sensor_.reset();
  ring_sensor_ = RingSensor(p_.ring_excess, ContactParams{}.air_cycles);
  ring_ = false;
  since_ring_s_ = since_loud_s_ = 1e9;
  silent_cutting_s_ = 0;
  contact_s_ = 0;
  inner_cycles_ = 0;
  rearm_ = false;
  refused_calls_ = 0;
  approached_ = approach_started_ = false;
  approach_s_ = approach_len_ = 0;
  have_last_q_ = have_last_p_ = false;
  reset_arcs(aux_);
  floor_.reset(arcs_.frame());
  target_ = main_.pose_at(0);
}

double ClosedLoopExecutor::max_depth_below_aux_mm() const {
  // The search's depth below T_aux, or the completion's below T_mod (the floor follows δ).
  return strategy_ == Strategy::kOpenLoop
             ? 0.0
             : std::max({p_.extra_depth_mm, p_.completion_depth_mm, p_.ring_depth_mm});
}

double ClosedLoopExecutor::max_feed_mm_s() const {
  return std::max({p_.v_set_mm_s, p_.retract_mm_s, p_.approach_mm_s});
}

void ClosedLoopExecutor::limit_move(double dt) {
  // Where the wanted target steps (a latch at the measured pose lagging the command, a new
  // pass's start), the commanded one follows at a bounded speed instead of jumping: the
  // loop's target-speed monitor would trip on the jump. A straight line between two targets
  // above the depth floor stays above it.
  const Eigen::Vector3d want = target_.translation();
  if (have_last_p_) {
    const double max_step = (1.25 * max_feed_mm_s() + kPlungeMmS) * dt;
    const Eigen::Vector3d d = want - last_p_;
    if (d.norm() > max_step) target_.translation() = last_p_ + d * (max_step / d.norm());
  }
  last_p_ = target_.translation();
  have_last_p_ = true;
}

void ClosedLoopExecutor::limit_turn(double dt) {
  const Eigen::Quaterniond want(target_.linear());
  if (have_last_q_) {
    const double angle = last_q_.angularDistance(want);
    const double max_rad = p_.max_turn_deg_s * M_PI / 180 * dt;
    if (angle > max_rad) target_.linear() = last_q_.slerp(max_rad / angle, want).toRotationMatrix();
  }
  last_q_ = Eigen::Quaterniond(target_.linear());
  have_last_q_ = true;
}

double ClosedLoopExecutor::turn_capped(double feed_mm_s, const Path& path, double s_mm) const {
  // Look a little ahead (5 mm), so that the feed is down before a tight turn begins.
  double turn = 0;
  for (double ahead = 0; ahead <= 5.0; ahead += 1.0)
    turn = std::max(turn, path.turn_rad_per_mm(s_mm + ahead));
  const double cap = p_.max_turn_deg_s * M_PI / 180 / std::max(turn, 1e-9);
  return std::min(feed_mm_s, cap);
}

double ClosedLoopExecutor::ramp(double target, double dt) {
  const double step = p_.accel_mm_s2 * dt;
  feed_ = std::clamp(target, feed_ - step, feed_ + step);
  return feed_;
}

void ClosedLoopExecutor::start_retract(const Eigen::Isometry3d& from) {
  phase_ = Phase::kRetract;
  retract_from_ = from;
  retracted_ = 0;
}

bool ClosedLoopExecutor::by_arcs_now() const {
  // Decided by the run (perception present when the cut began), not by this cycle.
  // With the ring (a 1.4 host) its own switch; without it the network's through-signal. Both
  // off by default (docs/execution.md: the network misses half the through cycles; the ring's
  // passes injured 5 of 100 on new skulls).
  return perceives_ &&
         (ring_sensor_.ready() ? p_.ring_completion > 0.5 : p_.sensed_completion > 0.5);
}

bool ClosedLoopExecutor::by_estimate_now() const {
  return breakthrough_ && ring_sensor_.ready() && p_.ring_estimate > 0.5;
}

bool ClosedLoopExecutor::gate_open() const {
  // A run without air levels (no force/sound, or an approach that began on the bone):
  // perception alone, as in 1.0. Decided by the run, so a cycle with late samples cannot
  // open the gate. Past ξ ≥ gate_xi, or on the passes after T_main, the gate is open whatever
  // contact says: a contact sensor that hears nothing must not hold a real breakthrough back
  // (bone 40 % thinner than planned would be needed to break through before).
  if (!contact_sensor_.ready()) return true;
  if (!ring_gate_open()) return false;
  if (main_.xi_at(s_) >= p_.gate_xi || phase_ == Phase::kResidual) return true;
  return contact_s_ >= p_.gate_contact_s && inner_cycles_ >= 5;
}

bool ClosedLoopExecutor::ring_gate_open() const {
  // A breakthrough is bone thinning to nothing under the cutter, and thin bone rings: a call
  // with no ring in the last gate_ring_s is the network hearing the outer table or the diploë
  // (2–5 mm left under the tip in the campaigns' premature calls). From gate_ring_xi on, and
  // on the passes after T_main, ξ alone opens the gate as before: a skull that does not ring
  // cannot hold a real breakthrough back past the last tenth of the plan.
  if (!ring_sensor_.ready() || p_.gate_ring_s <= 0 || phase_ != Phase::kMain) return true;
  if (main_.xi_at(s_) >= p_.gate_ring_xi) return true;
  return (p_.gate_ring_loud > 0.5 ? since_loud_s_ : since_ring_s_) <= p_.gate_ring_s;
}

bool ClosedLoopExecutor::held_by_ring() const {
  // A skull that never rang holds nothing. On one that did, the call is taken when a loud ring
  // has just stopped under a cutter that is cutting: the cut is through under the ball. Bone
  // rings; silence without cutting (a pass over a groove already cut) says nothing; silence as
  // a ring begins (the smoothing's first cycles) or after a faint one (3–3.5 mm of bone getting
  // thicker) is not a stop. On the search passes the bone is at or below T_aux already, and a
  // hold must not send them down past a breakthrough: a second of cutting in silence is taken.
  if (p_.hold_while_ring < 0.5 || since_ring_s_ >= 1e9) return false;
  const bool cutting = !contact_sensor_.ready() || contact_;
  if (ring_ || !cutting) return true;
  if (since_ring_s_ <= kLoudWindowS && since_loud_s_ <= kLoudWindowS) return false;
  return phase_ == Phase::kMain || silent_cutting_s_ < 1.0;
}

void ClosedLoopExecutor::approach(const ExecutorInput& in, double dt, ExecutorOutput* out) {
  // A straight line from where the tool is to T_main's start, before any cutting; the
  // spindle runs in air meanwhile, which is where the contact levels are learned.
  if (!approach_started_) {
    approach_started_ = true;
    approach_from_ = in.T_base_tcp;
    approach_len_ = (main_.pose_at(0).translation() - in.T_base_tcp.translation()).norm();
  }
  // The air levels are learned only while the tool is still clear of the bone (a tool already
  // at T_main's start may be touching it: those levels would hide every contact after).
  const bool clear = approach_len_ - approach_s_ > kAirClearanceMm;
  if (clear && in.force_n && in.sound_rms) contact_sensor_.learn_air(*in.force_n, *in.sound_rms);
  if (clear && in.ring_amplitude && in.ring_reference_amplitude)
    ring_sensor_.learn_air(*in.ring_amplitude, *in.ring_reference_amplitude);
  approach_s_ = std::min(approach_len_, approach_s_ + p_.approach_mm_s * dt);
  const double w = approach_len_ > 1e-9 ? approach_s_ / approach_len_ : 1.0;
  const Eigen::Isometry3d goal = main_.pose_at(0);
  target_ = Eigen::Isometry3d::Identity();
  target_.translation() = (1 - w) * approach_from_.translation() + w * goal.translation();
  target_.linear() = Eigen::Quaterniond(approach_from_.linear())
                         .slerp(w, Eigen::Quaterniond(goal.linear()))
                         .toRotationMatrix();
  // Arrived: the cut may begin. Without air levels (no force and sound, or an approach too
  // short to hear the idle spindle clear of the bone) contact is not sensed: the gate and the
  // completion by sensing are off for this run, as for a host that sends neither.
  if (approach_s_ >= approach_len_) approached_ = true;
  limit_move(dt);
  limit_turn(dt);
  *out = ExecutorOutput{};
  out->phase = Phase::kIdle;
  out->T_base_target = target_;
  out->feed_mm_s = p_.approach_mm_s;
}

void ClosedLoopExecutor::latch_breakthrough(const ExecutorInput& in) {
  // Latch the actual pose: where the tool broke through, not where it was told to be.
  breakthrough_ = true;
  p_breakthrough_ = in.T_base_tcp.translation();
  if (strategy_ == Strategy::kStop) return start_retract(in.T_base_tcp);
  projection_ = project_on_aux(p_breakthrough_, aux_, n_);
  const double up_mm = projection_->delta_mm.dot(n_);
  up_mm_ = std::max(0.0, up_mm);
  // The ring's arcs go down to ring_depth_mm below the lower of T_mod and T_aux; after a call
  // on the search passes, to the search's own floor (extra_depth_mm below T_aux, the loop's
  // depth guard): the search was going there on no evidence at all (920000: a call on T_aux
  // with 2.15 mm left kept 0.66 mm at the 1.5 mm floor).
  const bool searching = phase_ == Phase::kResidual;
  ring_floor_mm_ = searching ? std::max(0.0, p_.extra_depth_mm + up_mm) : p_.ring_depth_mm + up_mm_;
  // T_mod follows the groove no deeper than T_aux — or, after a call on the search passes,
  // than the search's floor.
  lower_max_mm_ = searching ? ring_floor_mm_ : up_mm_;
  arc_floor_mm_.fill(ring_floor_mm_);
  mod_.assign_translated(aux_, projection_->delta_mm);
  feed_ = std::min(feed_, p_.v_safe_mm_s);
  start_passes(mod_, projection_->s_ref_mm);
}

void ClosedLoopExecutor::start_passes(const Path& base, double start_s) {
  phase_ = Phase::kResidual;
  offset_mm_ = 0;
  base_ = &base;
  pass_start_ = start_s;
  settled_s_ = 0;
  pass_s_ = 0;
  pass_ = 1;
  reset_arcs(base);  // a new base path: nothing below it yet
  if (breakthrough_ && ring_sensor_.ready()) limit_untrusted_arcs(base);
  if (breakthrough_ && by_arcs_now() && p_.groove_floor > 0.5 && &base == &mod_)
    follow_groove_floor();
}

void ClosedLoopExecutor::follow_groove_floor() {
  // T_mod goes down, point by point, to the floor T_main already cut where that is deeper
  // (less kFloorMarginMm), and where that floor rang a fine step into the bone the ring
  // heard under it (at most half of it, and not past the ball's side where the plan raised
  // it): there the ball cuts, and is heard, again. Never below T_aux (after a call on the
  // search passes, the search's floor). Where T_mod is deeper than the floor by more than
  // the bone heard under it and a fine step, it goes up to there. The slope along the path is
  // limited (kFloorSlope) by lowering less or raising more, never the other way.
  const auto& pts = mod_.points();
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d& p = pts[i].p_mm;
    const double up_mm = floor_.above_mm(p);
    // The bone the ring heard under the floor, less what the ball's side needs on raised arcs.
    const double spare = floor_.bone_under_mm(p) - side_keep_mm(keep_mm_[size_t(arcs_.arc_of(p))]);
    double wanted_mm = 0;
    if (up_mm > -GrooveFloor::kAtFloorMm) {
      wanted_mm = std::max(0.0, up_mm - kFloorMarginMm);
      if (std::isfinite(spare) && spare / 2 >= kMinStepMm)
        wanted_mm = std::max(0.0, up_mm + std::min(p_.completion_step_mm, spare / 2));
    } else if (std::isfinite(spare)) {
      // Below the floor T_mod would cut what the ring heard there and more: where that is
      // more than one fine step past it, T_mod is raised to there (the rest is the ring's to
      // take, arc by arc). 930041/930046 with the truth for perception: T_mod's first pass
      // 0.5–0.6 mm into the dura where the bone was thinner than at the call.
      const double deepest_mm = std::max(0.0, spare) + p_.completion_step_mm;
      wanted_mm = std::min(0.0, up_mm + deepest_mm);
    }
    lower_mm_[i] = std::min(wanted_mm, lower_max_mm_);
  }
  // The slope limit: two sweeps each way (the loop is closed).
  const size_t n = pts.size();
  for (int sweep = 0; sweep < 2; ++sweep) {
    for (size_t i = 1; i < n; ++i)
      lower_mm_[i] =
          std::min(lower_mm_[i], lower_mm_[i - 1] + kFloorSlope * (pts[i].s_mm - pts[i - 1].s_mm));
    lower_mm_[0] = std::min(lower_mm_[0], lower_mm_[n - 1]);
    for (size_t i = n - 1; i-- > 0;)
      lower_mm_[i] =
          std::min(lower_mm_[i], lower_mm_[i + 1] + kFloorSlope * (pts[i + 1].s_mm - pts[i].s_mm));
    lower_mm_[n - 1] = std::min(lower_mm_[n - 1], lower_mm_[0]);
  }
  mod_.lower(lower_mm_, n_);
  // The arcs' depth below the lowered T_mod counts from there: each arc's floor is the ring's
  // less the most any point blending into it was lowered, so no target goes deeper than before.
  std::array<double, ArcMap::kArcs> lowered{};
  for (size_t i = 0; i < n; ++i) {
    auto& l = lowered[size_t(arcs_.arc_of(pts[i].p_mm))];
    l = std::max(l, lower_mm_[i]);
  }
  const size_t m = lowered.size();
  for (size_t a = 0; a < m; ++a)
    arc_floor_mm_[a] = std::max(0.0, ring_floor_mm_ - std::max({lowered[(a + m - 1) % m],
                                                                lowered[a], lowered[(a + 1) % m]}));
  arcs_.lower_caps(arc_floor_mm_);
}

void ClosedLoopExecutor::limit_untrusted_arcs(const Path& base) {
  // Where the plan raised T_aux to keep the ball's side (or its leaning underside) above the
  // inner surface, the tangent ball still has that much bone under its lowest point: the ring
  // there goes on after the groove is through, and following it takes the side into the dura
  // (the injuries of completion by the ring, docs/execution.md). Such arcs go no deeper than
  // completion_depth_mm; where the raise is small the ring stops about where the ball meets
  // the dura, and the arc may follow it to ring_depth_mm.
  std::array<double, ArcMap::kArcs> clearance{}, cap{};
  for (const auto& p : base.points()) {
    auto& c = clearance[size_t(arcs_.arc_of(p.p_mm))];
    c = std::max(c, p.clearance_mm);
  }
  // An arc is distrusted with its neighbours: the registration's error (≤ 2 mm) can move the
  // plan's slope by an arc (15°: 1.3 mm at R 5, 2.6 mm at R 10) against the bone.
  const size_t n = cap.size();
  for (size_t a = 0; a < n; ++a) {
    const double c = std::max({clearance[(a + n - 1) % n], clearance[a], clearance[(a + 1) % n]});
    const bool trusted = c <= p_.ring_trust_clearance_mm;
    cap[a] = trusted ? std::numeric_limits<double>::infinity() : p_.completion_depth_mm;
    keep_mm_[a] = trusted ? 0.0 : c;
  }
  arcs_.set_caps(cap);
}

double ClosedLoopExecutor::deeper_by_ring(double offset_mm, double thinnest_mm, double keep_mm,
                                          double arc_cap_mm, double floor_mm) const {
  // The fine step while it rings, within the arc's own cap, as without the estimate but
  // down to the ring's floor (arc_floor_mm_) …
  // … or, when more, toward the bone the ring says is left: all of it where the ring is
  // trusted (it stops at the silence), else down to the planned clearance less
  // ring_side_through_mm (the ball's side just through). Far from there, half the way:
  // halving keeps the step inside the bone under an estimate up to twice too thick.
  const double spare = thinnest_mm - side_keep_mm(keep_mm);
  // Where the plan raised the ball, the ring goes on under its lowest point after its side is
  // through: the fine step too stops there when the estimate says so (890032: an arc planned
  // 0.6 mm clear, 0.3 mm down by fine steps with ~0.2 mm ringing under it, cut the dura).
  double fine = p_.completion_step_mm;
  if (keep_mm > 0 && std::isfinite(thinnest_mm))
    fine = spare >= kMinStepMm ? std::min(fine, spare) : 0.0;
  double next =
      offset_mm + fine <= std::min(floor_mm, arc_cap_mm) + 1e-9 ? offset_mm + fine : offset_mm;
  if (!std::isfinite(thinnest_mm)) return next;
  const double step = std::min(p_.ring_max_step_mm, spare / 2);
  // Where the ring is trusted the fine step is the smallest (it stops at the silence); where
  // it is not, the halving goes on to within 2 × kMinStepMm of the clearance less
  // ring_side_through_mm.
  if (step >= (keep_mm > 0 ? kMinStepMm : fine))
    next = std::max(next, std::min(offset_mm + step, floor_mm));
  return next;
}

void ClosedLoopExecutor::reset_arcs(const Path& base) {
  // Arcs around the base loop's centroid, arc 0 starting at its first point.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : base.points()) centre += p.p_mm;
  centre /= static_cast<double>(base.points().size());
  Eigen::Vector3d u = base.points().front().p_mm - centre;
  if ((u - u.dot(n_) * n_).norm() < 1e-6) u = n_.unitOrthogonal();
  arcs_.reset(centre, n_, u);
}

void ClosedLoopExecutor::main_step(const ExecutorInput& in, bool reported, double dt) {
  if (reported) return latch_breakthrough(in);
  const double xi = main_.xi_at(s_, &hint_);
  s_ += ramp(turn_capped(xi < p_.xi_safe ? p_.v_set_mm_s : p_.v_safe_mm_s, main_, s_), dt) * dt;
  target_ = main_.pose_at(s_, &hint_);
  // T_main ended without a breakthrough: the bone is thicker than planned (or the
  // breakthrough went unheard). Go round T_aux, listening.
  if (s_ >= main_.length_mm()) start_passes(aux_, 0);
}

void ClosedLoopExecutor::pass_step(const ExecutorInput& in, double dt) {
  const Path& r = *base_;
  const double length = r.length_mm();
  const double s_now = pass_start_ + pass_s_;
  const double s_on = r.closed() ? std::fmod(s_now, length) : std::min(s_now, length);
  const bool by_arcs = by_arcs_now();
  // Bone left under this arc: perception's own signal this cycle does not say the tip is past
  // the bone. A missing reading counts as bone left (the arc goes deeper only by a step, under
  // the cap and the loop's depth guard). Contact is not asked: the kerf's walls are cut ~2 mm
  // past the bone, and a thin last shell is not heard (docs/execution.md).
  // With the ring: bone under the tool where it rings (silence after the breakthrough is a
  // column cut through, or nothing cut: either way no reason to go deeper); before any
  // breakthrough every arc still holds bone (the search goes down all round).
  if (by_arcs) {
    const bool bone =
        ring_sensor_.ready() ? !breakthrough_ || ring_ : !says_through(in, p_.through_threshold);
    // The estimate only once the arc's new depth is reached and the ring's smoothing has
    // followed it: read while the tool still plunges, it lags and says more bone than is left.
    // Only the passes after the breakthrough use it (by_estimate_now): no logarithm per cycle
    // otherwise.
    const double remaining_mm = by_estimate_now() && settled_s_ >= kSettleS
                                    ? ring_sensor_.remaining_mm(p_.ring_gain_at_0, p_.ring_decay_mm)
                                    : std::numeric_limits<double>::infinity();
    // The loop's last kSeamMm runs over what its start cut at the same depth (ArcMap::hear).
    const bool seam = r.closed() && pass_s_ > length - kSeamMm;
    arcs_.hear(in.T_base_tcp.translation(), bone, remaining_mm, seam);
  }
  // Where the last pass heard no bone the cutter only passes through: it may go at v_set.
  const bool free_arc = by_arcs && pass_ > 1 && arcs_.quiet(r.pose_at(s_on).translation());
  const double v = strategy_ == Strategy::kOpenLoop || !free_arc ? p_.v_safe_mm_s : p_.v_set_mm_s;
  pass_s_ += ramp(turn_capped(v, r, s_on), dt) * dt;
  // A closed loop is run once round from its start; an open one to its end.
  double s = pass_start_ + pass_s_;
  if (r.closed()) s = std::fmod(s, length);
  target_ = r.pose_at(s);
  const double wanted_mm = strategy_ == Strategy::kOpenLoop ? 0.0
                           : by_arcs
                               ? arcs_.offset_at(target_.translation())
                               : std::min(p_.extra_depth_mm, p_.extra_step_mm * double(pass_ - 1));
  // A new pass's step deeper is taken gradually (at kPlungeMmS), not as a jump in the target.
  const double max_change = kPlungeMmS * dt;
  offset_mm_ += std::clamp(wanted_mm - offset_mm_, -max_change, max_change);
  settled_s_ = std::abs(wanted_mm - offset_mm_) < 1e-3 ? settled_s_ + dt : 0.0;
  target_.translation() -= offset_mm_ * n_;
  const double run = r.closed() ? length : length - pass_start_;
  if (pass_s_ >= run) end_pass();
}

// A loop is done: go round again (arcs still cutting a step deeper), or retract.
void ClosedLoopExecutor::end_pass() {
  if (strategy_ == Strategy::kOpenLoop) return start_retract(target_);
  bool again = false;
  if (!by_arcs_now()) {
    // Nothing heard (a host without force and sound), or completion by sensing off: T_mod
    // once, as the paper; while
    // searching, T_aux at uniform steps deeper down to extra_depth_mm.
    again = !breakthrough_ && p_.extra_step_mm * pass_ <= p_.extra_depth_mm + 1e-9;
  } else {
    int capped = 0;
    // Before any breakthrough nothing is through anywhere: the search goes down at the uniform
    // step (a breakthrough met on the way down is latched there); after it, the fine step.
    const double step = breakthrough_ ? p_.completion_step_mm : p_.extra_step_mm;
    const double cap = !breakthrough_         ? p_.extra_depth_mm
                       : ring_sensor_.ready() ? p_.ring_depth_mm
                                              : p_.completion_depth_mm;
    const double fraction =
        breakthrough_ && ring_sensor_.ready() ? p_.ring_fraction : p_.completion_fraction;
    const int cutting =
        by_estimate_now()
            ? arcs_.end_pass_by(
                  fraction,
                  [this](int a, double offset_mm, double thinnest_mm, double arc_cap_mm) {
                    return deeper_by_ring(offset_mm, thinnest_mm, keep_mm_[size_t(a)], arc_cap_mm,
                                          arc_floor_mm_[size_t(a)]);
                  },
                  &capped)
            : arcs_.end_pass(fraction, step, cap, &capped);
    if (cutting == 0) sensed_free_ = true;  // a whole loop with no bone: the flap is free
    again = cutting > capped && pass_ < p_.max_passes;
  }
  if (!again) return start_retract(target_);  // done, or the extra depth is used up: never guess
  ++pass_;
  pass_s_ = 0;
  if (!base_->closed()) pass_start_ = 0;
}

void ClosedLoopExecutor::step(const ExecutorInput& in, ExecutorOutput* out) {
  if (!in.T_base_tcp.matrix().allFinite())
    throw std::invalid_argument("executor: the measured TCP pose is not finite");
  const double dt = in.dt_s;
  sensed_ =
      in.force_n && in.sound_rms && std::isfinite(*in.force_n) && std::isfinite(*in.sound_rms);
  if (phase_ == Phase::kMain && !approached_) {
    approach(in, dt, out);
    perceives_ = approached_ && in.perception_state.has_value();
    return;
  }
  const bool watches = strategy_ != Strategy::kOpenLoop;
  contact_ = sensed_ && contact_sensor_.in_contact(*in.force_n, *in.sound_rms);
  ring_ = in.ring_amplitude && in.ring_reference_amplitude &&
          ring_sensor_.update(*in.ring_amplitude, *in.ring_reference_amplitude, dt);
  since_ring_s_ = ring_ ? 0.0 : since_ring_s_ + dt;
  // Loud only while heard this cycle: a stale level (no ring data this cycle) or one click
  // in the unclipped smoothing is not a ring.
  since_loud_s_ = ring_ && ring_sensor_.loud() ? 0.0 : since_loud_s_ + dt;
  silent_cutting_s_ = !ring_ && contact_ ? silent_cutting_s_ + dt : 0.0;
  // Where the ball has been before the breakthrough, and what rang under it there: the floor
  // T_mod follows (follow_groove_floor).
  if (!breakthrough_ && p_.groove_floor > 0.5)
    floor_.reach(in.T_base_tcp.translation(),
                 ring_ && p_.ring_estimate > 0.5
                     ? ring_sensor_.remaining_mm(p_.ring_gain_at_0, p_.ring_decay_mm)
                     : std::numeric_limits<double>::infinity());
  if (contact_) contact_s_ += dt;
  if (in.perception_state && *in.perception_state == 3) ++inner_cycles_;
  const bool says_break =
      watches && !breakthrough_ && in.perception_state && *in.perception_state == 4;
  const bool open = says_break && gate_open();
  // A call the ring holds keeps its lock and is taken when the ring stops; one the gate
  // refuses is released, not kept for when the gate opens.
  const bool held = open && held_by_ring();
  const bool reported = open && !held;
  const bool refuse = says_break && !open;
  if (refuse && !rearm_) ++refused_calls_;
  rearm_ = refuse;
  if (phase_ == Phase::kMain) {
    main_step(in, reported, dt);
  } else if (phase_ == Phase::kResidual) {
    if (reported)
      latch_breakthrough(in);
    else
      pass_step(in, dt);
  }
  if (phase_ == Phase::kRetract) {
    retracted_ = std::min(p_.retract_mm, retracted_ + p_.retract_mm_s * dt);
    target_ = retract_from_;
    target_.translation() += retracted_ * n_;
    feed_ = p_.retract_mm_s;
    if (retracted_ >= p_.retract_mm) phase_ = Phase::kDone;
  }
  if (phase_ == Phase::kDone) feed_ = 0;
  limit_move(dt);
  limit_turn(dt);
  out->phase = phase_;
  out->T_base_target = target_;
  out->feed_mm_s = feed_;
  out->xi = main_.xi_at(s_, &hint_);
  out->breakthrough = breakthrough_;
  out->delta_mm = projection_ ? projection_->delta_mm : Eigen::Vector3d::Zero();
  out->pass = pass_;
  out->contact = contact_;
  out->ring = ring_;
  out->sensed_free = sensed_free_;
  out->arc_offset_max_mm = arcs_.max_offset_mm();
  out->rearm_perception = rearm_;
  out->refused_calls = refused_calls_;
}

}  // namespace cranio::execution
