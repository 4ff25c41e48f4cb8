// cranio-camera: a simulated depth camera looking at a skull in the simulated cell — the
// stand-in for the real camera in demos and tests. The skull is the ellipsoid phantom (the
// sim plugin's default), the real outer surface (../shared/data/meshes/skull-outer.obj, in
// the skull template's frame) or an anatomical phantom (that surface morphed per seed, face
// included); its mesh is written with --mesh-out so the same surface can be the model. Writes the
// view as a PCD (what a Kinect driver would save) and prints, as JSON, the truth: T_camera_model,
// T_base_camera (what a hand-eye calibration gives) and a rough initial guess (what the cell layout
// drawing gives).
//
//   cranio-camera --out view.pcd [--distance 600] [--view 0,-1,0.6] [--seed 1]
//                 [--skull-seed 1] [--unit m|mm] [--guess-error 8,6]
//                 [--skull ellipsoid|real|anatomical] [--mesh-out skull.stl] [--hd]
#include <boost/program_options.hpp>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "geometry/mesh_io.h"
#include "phantom/phantom_skull.h"
#include "registration/simulated_view.h"
#include "registration/skull_views.h"

namespace po = boost::program_options;
using namespace cranio;

namespace {

std::vector<double> numbers(const std::string& text, size_t n, const std::string& flag) {
  std::vector<double> out;
  std::stringstream s(text);
  for (std::string part; std::getline(s, part, ',');) out.push_back(std::stod(part));
  if (out.size() != n)
    throw po::error(flag + " needs " + std::to_string(n) + " comma-separated numbers");
  return out;
}

nlohmann::json rows(const Eigen::Isometry3d& T) {
  nlohmann::json r = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) r.push_back({T(i, 0), T(i, 1), T(i, 2), T(i, 3)});
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts("cranio-camera --out FILE.pcd [options]");
  // clang-format off
  opts.add_options()
      ("help,h", "this help")
      ("out,o", po::value<std::string>(), "the PCD to write")
      ("distance", po::value<double>()->default_value(600), "camera to window centre, mm")
      ("view", po::value<std::string>()->default_value("0,-1,0.6"), "direction from the skull towards the camera (model frame); the default, above the forehead, sees curvature that pins the pose (from straight above the phantom is an ambiguous dome)")
      ("seed", po::value<uint64_t>()->default_value(1), "noise seed")
      ("skull-seed", po::value<uint64_t>()->default_value(1), "phantom seed (the sim plugin's skull_seed)")
      ("unit", po::value<std::string>()->default_value("m"), "unit of the written cloud: m or mm")
      ("guess-error", po::value<std::string>()->default_value("8,6"), "initial guess error: mm,deg")
      ("skull", po::value<std::string>()->default_value("ellipsoid"), "ellipsoid (the phantom), real (the real outer surface) or anatomical (an anatomical phantom, --skull-seed)")
      ("mesh-out", po::value<std::string>(), "write the skull's mesh here (binary STL, mm): the model to register to")
      ("hd", "a 1280×960 camera (f = 1050 px) instead of the Kinect v1's 640×480")
      ("skull-mesh", po::value<std::string>()->default_value(CRANIO_SHARED_DATA "/meshes/skull-outer.obj"), "the real outer surface (OBJ)");
  // clang-format on
  po::variables_map vm;
  std::vector<double> view, guess;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    if (!vm.count("out")) throw po::error("--out is required");
    if (!(vm["distance"].as<double>() >= 400 && vm["distance"].as<double>() <= 3000))
      throw po::error("--distance must be in [400, 3000] mm (the sensor's range)");
    view = numbers(vm["view"].as<std::string>(), 3, "--view");
    guess = numbers(vm["guess-error"].as<std::string>(), 2, "--guess-error");
    registration::parse_unit(vm["unit"].as<std::string>());
    const std::string skull = vm["skull"].as<std::string>();
    if (skull != "ellipsoid" && skull != "real" && skull != "anatomical")
      throw po::error("--skull must be ellipsoid, real or anatomical");
  } catch (const std::exception& e) {
    std::cerr << "cranio-camera: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    const std::string kind = vm["skull"].as<std::string>();
    registration::SkullScene scene;
    if (kind == "ellipsoid") {
      phantom::PhantomParams params;
      params.seed = vm["skull-seed"].as<uint64_t>();
      auto skull = std::make_shared<const phantom::PhantomSkull>(params);
      scene = {"ellipsoid phantom", "ellipsoid",
               std::make_shared<geometry::TriangleMesh>(skull->mesh()),
               [skull](const Eigen::Vector3d& d) { return skull->outer_point_mm(d.normalized()); }};
    } else if (kind == "real") {
      scene = registration::real_skull_scene(vm["skull-mesh"].as<std::string>());
    } else {
      scene = registration::anatomical_scene(vm["skull-mesh"].as<std::string>(),
                                             vm["skull-seed"].as<uint64_t>());
    }
    if (vm.count("mesh-out")) {
      std::ofstream out(vm["mesh-out"].as<std::string>(), std::ios::binary);
      out << geometry::write_binary_stl(*scene.mesh);
      if (!out) throw std::runtime_error("cannot write " + vm["mesh-out"].as<std::string>());
    }
    const Eigen::Vector3d dir = Eigen::Vector3d(view[0], view[1], view[2]).normalized();
    const Eigen::Vector3d centre = scene.outer_point_mm(Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d T_camera_model =
        registration::look_at(centre, dir, vm["distance"].as<double>());
    const auto camera =
        vm.count("hd") ? registration::hd_depth_camera() : registration::DepthCamera{};
    const auto cloud = registration::simulate_depth_view(*scene.mesh, T_camera_model, camera,
                                                         vm["seed"].as<uint64_t>());
    registration::write_pcd(vm["out"].as<std::string>(), cloud,
                            registration::parse_unit(vm["unit"].as<std::string>()));
    // The sim plugin's default cell: the model 550 mm in front of the base, 150 mm up.
    Eigen::Isometry3d T_base_model = Eigen::Isometry3d::Identity();
    T_base_model.translation() = Eigen::Vector3d(550, 0, 150);
    std::mt19937_64 rng(vm["seed"].as<uint64_t>() + 17);
    std::normal_distribution<double> g(0, 1);
    Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
    E.linear() = Eigen::AngleAxisd(guess[1] * M_PI / 180,
                                   Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized())
                     .toRotationMatrix();
    E.translation() = guess[0] * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    std::cout << nlohmann::json{{"points", cloud.size()},
                                {"skull", scene.name},
                                {"window_mm", {centre.x(), centre.y(), centre.z()}},
                                {"file", vm["out"].as<std::string>()},
                                {"unit", vm["unit"].as<std::string>()},
                                {"T_camera_model", rows(T_camera_model)},
                                {"T_base_camera", rows(T_base_model * T_camera_model.inverse())},
                                {"initial_T_camera_model", rows(T_camera_model * E)}}
                     .dump(2)
              << "\n";
  } catch (const std::exception& e) {
    std::cerr << "cranio-camera: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
