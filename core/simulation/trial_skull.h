// The skull a simulated craniotomy trial is planned and milled on:
//   phantom     the ellipsoid (quick test skull): planned on its mesh, milled analytically;
//   anatomical  an anatomical phantom (core/phantom: the real outer surface, regional
//               thickness): planned on its synthetic CT (the 300 HU surface, as the server
//               imports a scan), milled on its own anatomy with the CT's density — a scan
//               measures the bone, it is not the bone (until 2026-12-24 the CT's columns were
//               the truth, and their 0.8 mm staircase the dura's shape; --scan-truth);
//   a CT file   (.mha, .nii): the same, with the file's bone threshold.
// Each gives window sites over its vault; a trial plans on `mesh` and mills the truth — the
// session path does the same through the server (with a CT file's columns).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "geometry/triangle_mesh.h"
#include "phantom/anatomical_skull.h"
#include "phantom/phantom_skull.h"
#include "simulation/ct_columns.h"

namespace cranio::simulation {

struct WindowChoice {
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();  // on the outer surface, model frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();      // outward
  std::string region;                                   // "frontal", … or "vertex"
};

class TrialSkull {
 public:
  // "phantom" or "anatomical" with a seed, or a CT file path (its bone at `iso_hu`).
  // `template_mesh`: the anatomical phantoms' outer surface (skull-outer.obj). Throws
  // std::invalid_argument naming what is wrong.
  static std::shared_ptr<const TrialSkull> make(const std::string& spec, uint64_t seed,
                                                const std::filesystem::path& template_mesh,
                                                double iso_hu = 300);

  const std::string& name() const { return name_; }  // "phantom-7", "anatomical-3", "headsq"
  const std::string& kind() const { return kind_; }  // "phantom", "anatomical", "ct"
  const geometry::TriangleMesh& mesh() const { return mesh_; }
  // The truth: a CT, or (null) the phantom of phantom_params().
  const std::shared_ptr<const CtVolume>& ct() const { return ct_; }
  const CtTruthParams& ct_params() const { return ct_params_; }
  const phantom::PhantomParams& phantom_params() const { return phantom_; }
  // The anatomical phantom behind the CT (null for the other kinds).
  const std::shared_ptr<const phantom::AnatomicalSkull>& anatomical() const { return anatomical_; }

  // A window of `radius_mm` drawn by `seed` where a surgeon would accept one (the anatomical
  // phantom's limits: thickness, curvature, midline and sinuses; the ellipsoid: within 25° of
  // the vertex; a CT file: an outward-facing point of its upper half). Throws
  // std::runtime_error when none is found.
  WindowChoice draw_window(double radius_mm, uint64_t seed) const;

 private:
  TrialSkull() = default;
  std::string name_, kind_;
  geometry::TriangleMesh mesh_;
  std::shared_ptr<const CtVolume> ct_;
  CtTruthParams ct_params_;
  phantom::PhantomParams phantom_;
  std::shared_ptr<const phantom::AnatomicalSkull> anatomical_;
};

}  // namespace cranio::simulation
