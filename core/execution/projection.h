// Algorithm 2, stage 2 (paper eq. (6)): project the latched breakthrough point onto T_aux
// along the local normal n̂ (within the frame {u, v, n̂}), and the axial compensation δ.
#pragma once

#include <Eigen/Core>

#include "execution/path.h"

namespace cranio::execution {

struct Projection {
  Eigen::Vector3d
      p_ref_mm;           // the point of T_aux on the line p_breakthrough + t n̂, or nearest to it
  double s_ref_mm = 0;    // its arc length along T_aux
  double lateral_mm = 0;  // distance from that line (0 when the line meets T_aux)
  Eigen::Vector3d delta_mm;  // δ = [(p_breakthrough − p_ref) · n̂] n̂
};

// n must be a unit vector (the window axis, pointing out of the skull).
Projection project_on_aux(const Eigen::Vector3d& p_breakthrough_mm, const Path& aux,
                          const Eigen::Vector3d& n);

}  // namespace cranio::execution
