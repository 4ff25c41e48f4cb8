// cranio-phantom: writes the parametric phantom skull as a binary STL (mm).
//   cranio-phantom --out skull.stl [--seed N] [--rings R --segments S] [--info]
#include <boost/program_options.hpp>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "geometry/mesh_io.h"
#include "phantom/phantom_skull.h"

namespace po = boost::program_options;

int main(int argc, char** argv) {
  po::options_description opts("cranio-phantom: write the phantom skull as binary STL (mm)");
  opts.add_options()("help,h", "this help")("out,o", po::value<std::string>(), "output .stl file")(
      "seed", po::value<uint64_t>()->default_value(1), "random seed of the shape and thickness")(
      "rings", po::value<int>()->default_value(120), "latitude bands")(
      "segments", po::value<int>()->default_value(240), "longitude segments")(
      "info", "print the mesh size and vault thickness as JSON");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "cranio-phantom: error: " << e.what() << "\n";
    return 2;
  }
  if (vm.count("help") || !vm.count("out")) {
    std::cout << opts;
    return vm.count("help") ? 0 : 2;
  }
  try {
    cranio::phantom::PhantomParams p;
    p.seed = vm["seed"].as<uint64_t>();
    p.rings = vm["rings"].as<int>();
    p.segments = vm["segments"].as<int>();
    const cranio::phantom::PhantomSkull skull(p);
    const auto mesh = skull.mesh();
    std::ofstream out(vm["out"].as<std::string>(), std::ios::binary);
    if (!out) throw std::runtime_error("cannot write " + vm["out"].as<std::string>());
    const std::string stl = cranio::geometry::write_binary_stl(mesh);
    out.write(stl.data(), static_cast<std::streamsize>(stl.size()));
    if (vm.count("info")) {
      const auto top = skull.outer_point_mm(Eigen::Vector3d::UnitZ());
      std::cout << nlohmann::json{{"triangles", mesh.triangles.size()},
                                  {"vertices", mesh.vertices_mm.size()},
                                  {"vertex_mm", {top.x(), top.y(), top.z()}},
                                  {"vertex_thickness_mm",
                                   skull.thickness_mm(Eigen::Vector3d::UnitZ())}}
                       .dump()
                << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "cranio-phantom: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
