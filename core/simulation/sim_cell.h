// The simulated work cell: an LBR iiwa 14 with a spindle and a 4 mm ball-end cutter, the
// patient's true skull (which differs from the planning model by a registration error), an
// F/T sensor and a microphone. One cycle() is one 10 ms control cycle: a Cartesian target in,
// joint and TCP feedback plus 10 force and ~441 audio samples out.
//
// Models (docs/simulator.md): the joint servo follows the commanded joints with a first-order
// lag; the commanded joints come from the allocation-free DLS step with velocity limits; the
// tool deflects along its axis under the thrust (implicit, as in the plate trial), so the tip
// lags in bone and springs forward as it thins; removal, force and sound run at 1 kHz.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "phantom/anatomical_skull.h"
#include "phantom/phantom_skull.h"
#include "robot/kinematic_chain.h"
#include "simulation/bone_dexels.h"
#include "simulation/compliance.h"
#include "simulation/ct_columns.h"
#include "simulation/cutting_force.h"
#include "simulation/mesh_columns.h"
#include "simulation/sound_synth.h"

namespace cranio::simulation {

struct SimCellParams {
  uint64_t seed = 1;
  phantom::PhantomParams skull;  // the ground-truth skull, model frame
  // When set, the truth is this CT volume instead of the phantom (model frame = the volume's).
  std::shared_ptr<const CtVolume> ct;
  CtTruthParams ct_params;
  // When set (and no CT), the truth is this two-surface mesh's columns (model frame).
  std::shared_ptr<const MeshColumns> mesh;
  // When set, the bone's layers are this anatomical phantom's own (along_line), and a CT (its
  // synthetic scan) gives only the density: the scan is a measurement of the bone, not the bone.
  // Its 0.8 mm voxels' 300 HU surface has steps: the inner surface under a window rises up to
  // 0.7 mm in 0.5 mm where the anatomy rises ≤ 0.34 (docs/simulator.md).
  std::shared_ptr<const phantom::AnatomicalSkull> anatomical;
  Eigen::Vector3d window_center_model_mm = Eigen::Vector3d::Zero();  // where the dexels go
  Eigen::Vector3d window_axis_model = Eigen::Vector3d::UnitZ();      // out of the skull
  double window_half_width_mm = 16;
  double dexel_spacing_mm = 0.1;
  Eigen::Isometry3d T_base_model = Eigen::Isometry3d::Identity();  // where the plan thinks it is
  Eigen::Isometry3d T_model_true =
      Eigen::Isometry3d::Identity();  // registration error [model ← true]
  Eigen::Isometry3d T_flange_tcp = Eigen::Isometry3d::Identity();
  // Skull shift during milling (base frame), ramped in over ramp_s from at_s; at_s < 0: none.
  Eigen::Vector3d skull_shift_mm = Eigen::Vector3d::Zero();
  double skull_shift_at_s = -1;
  double skull_shift_ramp_s = 0.5;
  double servo_time_constant_s = 0.02;        // [A]
  double stiffness_n_per_mm = 25;             // [A]
  double compliance_time_constant_s = 0.015;  // [A]
  CutterParams cutter;
  SensorNoise noise;
  SoundParams sound;
  std::vector<float> background;  // room noise at sound.rate_hz
  // The code path before the 2026-12-18 speed-up (every dexel line under the ball visited,
  // libm's sin in the diploë's density): what sim_bench and the equivalence test compare to.
  bool reference_path = false;
};

struct CellFeedback {
  double time_s = 0;
  robot::JointVector q;
  Eigen::Isometry3d T_base_tcp;  // measured (from joints; the deflection is not measured)
  std::array<std::array<double, 6>, 10> wrench;
  int wrench_count = 0;
  std::vector<float>* audio = nullptr;  // filled with this cycle's samples (caller-owned)
  uint8_t truth_label = 0;  // 4 from the first exposure of the dura on, wherever the tool is
  // The ball's lowest point is below the inner surface where it is now: the bone is cut
  // through here (truth for a per-arc oracle; the label above is global once exposed).
  bool tip_through = false;
  // The label as the tool sees it here: 4 only where the tip is through, else the layer it
  // cuts (0 when it cuts nothing). Before the first exposure it equals truth_label; what a
  // network must learn to give completion by sensing its per-arc through-signal.
  uint8_t local_label = 0;
  // Bone left under the ball's lowest point (mm to the inner surface there; ≤ 0 once through,
  // NaN off the bone): how early or late a declared breakthrough was, for the reports.
  double bone_below_tip_mm = std::numeric_limits<double>::quiet_NaN();
};

class SimCell {
 public:
  static constexpr double kCycleS = 0.01;
  static constexpr int kSubsteps = 10;

  // Throws std::invalid_argument for parameters that make no sense.
  SimCell(const robot::KinematicChain& chain, const SimCellParams& params,
          const robot::JointVector& q0);

  // One cycle. `target` absent: hold. `spindle_on` false: no cutting, idle silence. There is
  // no feed argument: the motion comes from the targets, and the chip thickness from the
  // tip's real speed.
  void cycle(const std::optional<Eigen::Isometry3d>& T_base_target, bool spindle_on,
             CellFeedback* out);

  const BoneDexels& bone() const { return *bone_; }
  // Ground truth for the report: penetration, exposure, times.
  double max_penetration_mm() const { return bone_->max_penetration_mm(); }
  bool dura_exposed() const { return bone_->dura_exposed(); }
  double breakthrough_time_s() const { return breakthrough_time_s_; }
  // DESIGN's overshoot: deepest point beyond the inner surface from true breakthrough until
  // the tool first stops descending (along the window axis) for a cycle.
  double overshoot_mm() const { return overshoot_mm_; }
  // Cycles whose sound carried a burst (a dense strut cut in the diploë).
  int bursts() const { return bursts_; }
  Eigen::Vector3d skull_shift_at(double t_s) const;
  double time_s() const { return time_s_; }
  const Eigen::Isometry3d& T_base_true() const { return T_base_true_; }
  const robot::KinematicChain& chain() const { return chain_; }

  // Surgical truth along the window's contour: bone left on the dexel lines at `radius_mm`
  // from the window centre, at `samples` angles (residual-bone map, mm).
  std::vector<double> residual_along_circle(double radius_mm, int samples) const;

  // DESIGN's residual, "bone left under the groove along the contour, per φ": at each of
  // `samples` angles round the true window centre, the least bone left on the dexel lines
  // within ±band_mm of `radius_mm` (inwards at most a third of it: a hole in the flap is not
  // the groove) — the groove's bottom wherever the registration error,
  // the skull's shift or the executor put it, not the planned circle (1.5 mm of registration
  // error put the planned circle on the groove's wall, 0.6 mm above its bottom).
  std::vector<double> residual_under_groove(double radius_mm, double band_mm, int samples) const;

  // The DESIGN's default truth thresholds: an injury is > 0.5 mm into the dura; a flap is free
  // when at most 0.5 mm of bone is left all the way round (breakable with forceps).
  static constexpr double kDuralInjuryMm = 0.5;
  static constexpr double kFreeFlapResidualMm = 0.5;
  static constexpr double kGrooveBandMm = 4.0;  // ≥ registration error + skull shift + ball radius
  struct ContourTruth {
    std::vector<double> residual_mm;  // under the groove, every 1°
    double mean_mm = 0, max_mm = 0;
    bool flap_free = false;
    double planned_circle_max_mm = 0;  // on the planned circle itself (the figure before)
  };
  ContourTruth contour_truth(double radius_mm) const;
  bool dural_injury() const { return max_penetration_mm() > kDuralInjuryMm; }

 private:
  robot::KinematicChain chain_;
  SimCellParams p_;
  phantom::PhantomSkull skull_;
  Eigen::Isometry3d T_base_true_;
  std::unique_ptr<BoneDexels> bone_;
  std::unique_ptr<DensityField> density_;
  ForceSensor sensor_;
  SoundSynth synth_;
  BurstDetector bursts_detector_;
  AxialCompliance compliance_;
  robot::JointVector q_cmd_, q_meas_;
  double time_s_ = 0, breakthrough_time_s_ = -1, overshoot_mm_ = 0;
  bool overshoot_open_ = false;
  int bursts_ = 0;
  Eigen::Vector3d last_tip_;
  uint64_t audio_written_ = 0;
  int cycles_ = 0;
};

}  // namespace cranio::simulation
