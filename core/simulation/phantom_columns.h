// Dexel columns of the phantom skull: where a line crosses its outer and inner surfaces, with
// the table boundaries from the phantom's layer thicknesses (measured radially, applied along
// the line: the lines run within a few degrees of the radial direction over a window).
#pragma once

#include "phantom/anatomical_skull.h"
#include "phantom/phantom_skull.h"
#include "simulation/bone_dexels.h"

namespace cranio::simulation {

// The line is p + t·c; depths are t. Searches t ∈ [-search_mm, +search_mm].
Column phantom_column(const phantom::PhantomSkull& skull, const Eigen::Vector3d& p_mm,
                      const Eigen::Vector3d& c, double search_mm = 30.0);

// An anatomical phantom's column: its own layers along the line (AnatomicalSkull::along_line),
// depths t as above.
Column anatomy_column(const phantom::AnatomicalSkull& skull, const Eigen::Vector3d& p_mm,
                      const Eigen::Vector3d& c);

}  // namespace cranio::simulation
