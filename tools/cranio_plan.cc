// cranio-plan: plans a craniotomy window on a model file, without a server.
//
//   cranio-plan MODEL --center x,y,z [--axis x,y,z] --radius R --depth-per-turn P --tilt DEG
//               [--unit mm|cm|m|in] [--iso-hu HU] [--json | --csv main|aux] [--out FILE]
//
// Without --axis the outer surface normal at the centre is used. The plan's warnings (an air
// cavity crossed, bone beyond the inner surface) go to standard error in every mode. Exit
// codes: 0 planned, 2 bad usage, 3 the model or the plan was refused (the reason is printed,
// with details).
#include <boost/program_options.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include "geometry/model_import.h"
#include "planning/plan_json.h"
#include "planning/planner.h"
#include "util/format.h"

namespace po = boost::program_options;
using nlohmann::json;

namespace {

json parse_vec(const std::string& text, const std::string& flag) {
  std::stringstream in(text);
  json v = json::array();
  std::string part;
  while (std::getline(in, part, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(part, &used));
      if (used != part.size()) throw std::invalid_argument(part);
    } catch (const std::exception&) {
      throw po::error(flag + " must be three numbers separated by commas, got '" + text + "'");
    }
  }
  if (v.size() != 3)
    throw po::error(flag + " must be three numbers separated by commas, got '" + text + "'");
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts("cranio-plan MODEL [options]");
  // clang-format off
  opts.add_options()
      ("help,h", "this help")
      ("model", po::value<std::string>(), "mesh (.stl .obj .ply) or CT (.mha .nii .nii.gz .zip)")
      ("center", po::value<std::string>(), "window centre x,y,z in mm (model frame)")
      ("axis", po::value<std::string>(), "outward axis n̂ x,y,z (default: outer normal at the centre)")
      ("radius", po::value<double>(), "window radius R, mm")
      ("depth-per-turn", po::value<double>(), "depth per spiral turn P, mm")
      ("tilt", po::value<double>(), "tool tilt θ from the path tangent, degrees")
      ("spacing", po::value<double>(), "waypoint spacing, mm")
      ("sigma", po::value<double>(), "orientation smoothing σ, mm")
      ("dura-margin", po::value<double>(), "stop this far above the inner surface, mm")
      ("feed", po::value<double>(), "feed for the expected time, mm/s")
      ("unit", po::value<std::string>(), "unit of a mesh file: mm, cm, m or in")
      ("iso-hu", po::value<double>(), "bone threshold for a CT volume (default 300 HU)")
      ("merge-gap", po::value<double>(), "air gaps narrower than this are inside the bone, mm (default 4)")
      ("tip-on-contour", "no ball clearance: the tip on the inner contour, as the paper")
      ("json", "write the whole plan as JSON")
      ("csv", po::value<std::string>(), "write one trajectory as CSV: main or aux")
      ("out,o", po::value<std::string>(), "write to this file instead of standard output");
  // clang-format on
  po::positional_options_description pos;
  pos.add("model", 1);
  po::variables_map vm;
  json request = json::object();
  try {
    po::store(po::command_line_parser(argc, argv).options(opts).positional(pos).run(), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    if (!vm.count("model")) throw po::error("MODEL is required");
    if (!vm.count("center")) throw po::error("--center is required");
    request["center_mm"] = parse_vec(vm["center"].as<std::string>(), "--center");
    if (vm.count("axis"))
      request["axis"] = parse_vec(vm["axis"].as<std::string>(), "--axis");
    else
      request["use_outer_normal"] = true;
    const std::pair<const char*, const char*> numeric[] = {{"radius", "radius_mm"},
                                                           {"depth-per-turn", "depth_per_turn_mm"},
                                                           {"tilt", "tilt_deg"},
                                                           {"spacing", "waypoint_spacing_mm"},
                                                           {"sigma", "smoothing_sigma_mm"},
                                                           {"dura-margin", "dura_margin_mm"},
                                                           {"feed", "feed_mm_s"},
                                                           {"merge-gap", "merge_gap_mm"}};
    for (const auto& [flag, field] : numeric)
      if (vm.count(flag)) request[field] = vm[flag].as<double>();
    if (vm.count("tip-on-contour")) request["ball_clearance"] = false;
    if (vm.count("csv") && vm["csv"].as<std::string>() != "main" &&
        vm["csv"].as<std::string>() != "aux")
      throw po::error("--csv takes main or aux");
  } catch (const po::error& e) {
    std::cerr << "cranio-plan: error: " << e.what() << " (see --help)\n";
    return 2;
  }

  const std::string path = vm["model"].as<std::string>();
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::cerr << "cranio-plan: error: cannot read " << path << "\n";
    return 2;
  }
  std::ostringstream bytes;
  bytes << in.rdbuf();
  try {
    cranio::geometry::ImportOptions options;
    if (vm.count("unit")) options.unit = vm["unit"].as<std::string>();
    if (vm.count("iso-hu")) options.iso_hu = vm["iso-hu"].as<double>();
    const auto model = cranio::geometry::import_model(bytes.str(), path, "", options);
    const auto req = cranio::planning::request_from_json(request);
    const auto result = cranio::planning::plan(model.mesh, req);
    std::ofstream file;
    if (vm.count("out")) {
      file.open(vm["out"].as<std::string>());
      if (!file) throw std::runtime_error("cannot write " + vm["out"].as<std::string>());
    }
    std::ostream& out = vm.count("out") ? file : std::cout;
    for (const auto& w : result.warnings)
      std::cerr << "cranio-plan: warning (" << w.code << "): " << w.message << "\n";
    out.precision(10);
    if (vm.count("json")) {
      out << cranio::planning::result_to_json(result, req).dump() << "\n";
    } else if (vm.count("csv")) {
      const auto& pathway =
          vm["csv"].as<std::string>() == "main" ? result.main_path : result.aux_path;
      const auto& cols = cranio::planning::waypoint_columns();
      for (size_t i = 0; i < cols.size(); ++i) out << (i ? "," : "") << cols[i];
      out << "\n";
      for (const auto& w : pathway) {
        const auto row = cranio::planning::waypoint_row(w);
        for (size_t i = 0; i < row.size(); ++i) out << (i ? "," : "") << row[i];
        out << "\n";
      }
    } else {
      out << "planned " << path << ": " << result.n_turns << " turns, ΔH " << result.delta_h_mm
          << " mm, T_main " << result.main_path.size() << " waypoints (" << result.main_length_mm
          << " mm), T_aux " << result.aux_path.size() << " waypoints, expected "
          << result.expected_time_s << " s\n";
      using cranio::fmt_number;
      for (const auto& g : result.gaps)
        out << "  gaps " << g.kind << " at φ " << g.from_deg << "°–" << g.to_deg << "° (" << g.lines
            << " lines): " << fmt_number(g.width_min_mm, 2) << "–" << fmt_number(g.width_max_mm, 2)
            << " mm wide, " << fmt_number(g.depth_min_mm, 2) << "–" << fmt_number(g.depth_max_mm, 2)
            << " mm under the outer surface\n";
    }
  } catch (const cranio::geometry::ImportError& e) {
    std::cerr << "cranio-plan: model refused (" << e.code() << "): " << e.what() << "\n"
              << e.details().dump() << "\n";
    return 3;
  } catch (const cranio::planning::PlanError& e) {
    std::cerr << "cranio-plan: plan refused (" << e.code() << "): " << e.what() << "\n"
              << e.details().dump() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "cranio-plan: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
