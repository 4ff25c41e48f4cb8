#include "cell_description.h"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "install_layout.h"
#include "robot/kinematic_chain.h"

namespace cranio::server {
namespace {

constexpr const char* kUrdfName = "iiwa14.urdf";

}  // namespace

CellDescription load_cell_description(const std::filesystem::path& configured_dir) {
  CellDescription out;
  std::vector<std::filesystem::path> candidates;
  if (!configured_dir.empty()) {
    candidates.push_back(configured_dir / kUrdfName);
  } else {
    if (const auto installed = installed_cell_dir(); !installed.empty())
      candidates.push_back(installed / kUrdfName);
    candidates.push_back(std::filesystem::path(CRANIO_BUILD_CELL_DIR) / kUrdfName);
  }
  for (const auto& file : candidates) {
    std::ifstream in(file);
    if (!in) continue;
    std::ostringstream text;
    text << in.rdbuf();
    try {
      const auto chain = robot::KinematicChain::from_urdf(text.str(), "link_0", "link_ee");
      for (const auto& j : chain.joints())
        out.joint_limit_rad.push_back(std::min(std::abs(j.lower_rad), std::abs(j.upper_rad)) -
                                      M_PI / 180);
    } catch (const std::exception& e) {
      out.problem = file.string() + " is not a usable robot description: " + e.what();
      return out;
    }
    if (out.joint_limit_rad.size() != 7) {
      out.problem = file.string() + " does not describe a 7-joint arm (link_0 … link_ee)";
      out.joint_limit_rad.clear();
      return out;
    }
    out.urdf_file = std::filesystem::weakly_canonical(file);
    out.urdf_text = text.str();
    return out;
  }
  out.problem = "no robot description: " + std::string(kUrdfName) + " not found in " +
                (configured_dir.empty() ? candidates.front().parent_path().string() + " or " +
                                              candidates.back().parent_path().string()
                                        : configured_dir.string()) +
                " (set --cell-dir)";
  return out;
}

}  // namespace cranio::server
