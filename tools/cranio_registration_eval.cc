// cranio-registration-eval: registration measured on random views of anatomical skulls with
// a known truth — the basin (error at the window from guesses up to --guess mm / deg), the
// time, and whether the TRE estimate can be trusted (calibration). One JSON line per view
// with --jsonl; a summary per skull kind and over all on stdout.
//
//   cranio-registration-eval --views 200 --seed 930000 [--skulls real,anatomical,ellipsoid]
//       [--anatomical-skulls 6] [--guess 15,15] [--method robust|point_to_plane|gicp]
//       [--tre-gain 1 --tre-floor 0] [--threads 2] [--jsonl views.jsonl]
#include <algorithm>
#include <atomic>
#include <boost/program_options.hpp>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "plot/scatter_plot.h"
#include "registration/model_registration.h"
#include "registration/skull_views.h"

namespace po = boost::program_options;
using namespace cranio;
using nlohmann::json;

namespace {

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  for (std::string part; std::getline(s, part, ',');) out.push_back(part);
  return out;
}

struct Outcome {
  std::string skull, kind;
  double error_mm = 0, guess_mm = 0, guess_deg = 0, tre_mm = 0, fitness = 0, fine_ms = 0,
         total_ms = 0, observability = 0, tre_cov_mm = 0, tre_spread_mm = 0;
  bool acceptable = false, failed = false;
  std::string failure;
  size_t points = 0;
  int iterations = 0, starts = 0, probes = 0;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
}

json summary(const std::vector<const Outcome*>& all) {
  std::vector<double> err, fine, total, ratio;
  int good = 0, covered = 0, within3 = 0, false_accept = 0, accepted = 0, failed = 0;
  for (const auto* o : all) {
    if (o->failed) {
      ++failed;
      continue;
    }
    err.push_back(o->error_mm);
    fine.push_back(o->fine_ms);
    total.push_back(o->total_ms);
    good += o->error_mm <= 0.5;
    covered += o->error_mm <= o->tre_mm;
    within3 += o->tre_mm <= 3 * o->error_mm;
    ratio.push_back(o->tre_mm / std::max(1e-9, o->error_mm));
    accepted += o->acceptable;
    false_accept += o->acceptable && o->error_mm > 2.0;
  }
  const double n = double(all.size()), ok = double(err.size());
  return {{"views", all.size()},
          {"failed", failed},
          {"within_0_5_mm", good / std::max(1.0, n)},
          {"error_mm",
           {{"median", quantile(err, 0.5)},
            {"p95", quantile(err, 0.95)},
            {"max", err.empty() ? 0 : *std::max_element(err.begin(), err.end())}}},
          {"tre",
           {{"covers_true_error", covered / std::max(1.0, ok)},
            {"at_most_3x_true_error", within3 / std::max(1.0, ok)},
            {"ratio_estimate_to_true_median", quantile(ratio, 0.5)}}},
          {"acceptable", accepted},
          {"acceptable_with_error_over_2_mm", false_accept},
          {"fine_ms", {{"median", quantile(fine, 0.5)}, {"p95", quantile(fine, 0.95)}}},
          {"total_ms", {{"median", quantile(total, 0.5)}, {"p95", quantile(total, 0.95)}}}};
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts("cranio-registration-eval [options]");
  // clang-format off
  opts.add_options()
      ("help,h", "this help")
      ("views", po::value<int>()->default_value(200), "random views")
      ("seed", po::value<uint64_t>()->default_value(930000), "view i draws from seed + i")
      ("skulls", po::value<std::string>()->default_value("real,anatomical"), "kinds, taken in turn: real, anatomical (face in view), vault (the dome alone), ellipsoid, ct (a real CT's bone surface, --ct)")
      ("anatomical-skulls", po::value<int>()->default_value(6), "anatomical phantoms (seeds seed+1 …)")
      ("guess", po::value<std::string>()->default_value("15,15"), "the guess's largest error: mm,deg about the window")
      ("method", po::value<std::string>()->default_value("robust"), "fine stage: robust, point_to_plane or gicp")
      ("tre-gain", po::value<double>()->default_value(-1), "TRE covariance gain (default: the server's)")
      ("tre-floor", po::value<double>()->default_value(-1), "TRE floor, mm (default: the server's)")
      ("view", po::value<std::string>(), "a fixed camera: direction x,y,z from the vertex towards it, 600 mm (default: random views)")
      ("kinect", "the Kinect v1's 640×480 camera instead of 1280×960")
      ("tree", "robust ICP: pairs from the k-d tree, not the closest-point grids")
      ("global", po::value<std::string>(), "no guess: the global coarse stage, rotation_search or fpfh")
      ("noise", po::value<double>()->default_value(2.85), "depth noise σ at 1 m, mm (σ grows as z²)")
      ("fine-voxel", po::value<double>()->default_value(-1), "robust ICP: the dense stages' grid, mm")
      ("max-points", po::value<int>()->default_value(-1), "robust ICP: points per dense stage")
      ("final-mm", po::value<double>()->default_value(-1), "robust ICP: the last stage's pair distance, mm")
      ("threads", po::value<int>()->default_value(2), "worker threads")
      ("mesh", po::value<std::string>()->default_value(CRANIO_SHARED_DATA "/meshes/skull-outer.obj"), "the real outer surface (OBJ)")
      ("ct", po::value<std::string>()->default_value(CRANIO_SHARED_DATA "/ct/headsq.mha"), "the CT of --skulls ct")
      ("ct-iso-hu", po::value<double>()->default_value(1150), "its bone threshold, HU (headsq.mha: 1150)")
      ("jsonl", po::value<std::string>(), "write one JSON line per view here")
      ("svg-basin", po::value<std::string>(), "write the basin plot (error after vs the guess) here")
      ("svg-calibration", po::value<std::string>(), "write the TRE calibration plot (estimate vs true error) here");
  // clang-format on
  po::variables_map vm;
  std::vector<std::string> kinds;
  double guess_mm = 0, guess_deg = 0;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    if (vm["views"].as<int>() < 1) throw po::error("--views must be at least 1");
    if (vm["threads"].as<int>() < 1) throw po::error("--threads must be at least 1");
    if (vm["anatomical-skulls"].as<int>() < 1) throw po::error("--anatomical-skulls must be ≥ 1");
    kinds = split(vm["skulls"].as<std::string>());
    for (const auto& k : kinds)
      if (k != "real" && k != "anatomical" && k != "vault" && k != "ellipsoid" && k != "ct")
        throw po::error("--skulls: unknown kind '" + k +
                        "' (real, anatomical, vault, ellipsoid, ct)");
    if (kinds.empty()) throw po::error("--skulls names no kind");
    const auto g = split(vm["guess"].as<std::string>());
    if (g.size() != 2) throw po::error("--guess needs mm,deg");
    guess_mm = std::stod(g[0]), guess_deg = std::stod(g[1]);
    if (!(guess_mm >= 0 && guess_deg >= 0 && guess_deg <= 90))
      throw po::error("--guess: mm ≥ 0, 0 ≤ deg ≤ 90");
    const std::string m = vm["method"].as<std::string>();
    if (m != "robust" && m != "point_to_plane" && m != "gicp")
      throw po::error("--method must be robust, point_to_plane or gicp");
  } catch (const std::exception& e) {
    std::cerr << "cranio-registration-eval: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  std::optional<Eigen::Vector3d> fixed_view;
  if (vm.count("view")) {
    const auto v = split(vm["view"].as<std::string>());
    if (v.size() != 3) {
      std::cerr << "cranio-registration-eval: error: --view needs x,y,z\n";
      return 2;
    }
    try {
      const Eigen::Vector3d d(std::stod(v[0]), std::stod(v[1]), std::stod(v[2]));
      if (!(d.norm() > 1e-9) || !d.allFinite()) throw std::invalid_argument("zero");
      fixed_view = d.normalized();
    } catch (const std::exception&) {
      std::cerr << "cranio-registration-eval: error: --view needs three numbers, not all 0\n";
      return 2;
    }
  }
  const int views = vm["views"].as<int>();
  const uint64_t seed = vm["seed"].as<uint64_t>();
  const std::string method = vm["method"].as<std::string>();
  registration::ModelRegistrationOptions base;
  base.base.fine_method = method;
  if (vm["fine-voxel"].as<double>() > 0) base.icp.fine_voxel_mm = vm["fine-voxel"].as<double>();
  if (vm["max-points"].as<int>() > 0)
    base.icp.max_points_per_stage = size_t(vm["max-points"].as<int>());
  if (vm["final-mm"].as<double>() > 0) base.icp.final_distance_mm = vm["final-mm"].as<double>();
  if (vm.count("tree")) base.icp.closest_point_grid = false;
  const bool global = vm.count("global") > 0;
  if (global) {
    base.global_method = vm["global"].as<std::string>();
    if (base.global_method != "rotation_search" && base.global_method != "fpfh") {
      std::cerr << "cranio-registration-eval: error: --global must be rotation_search or fpfh\n";
      return 2;
    }
  }
  if (vm["tre-gain"].as<double>() >= 0) base.tre_covariance_gain = vm["tre-gain"].as<double>();
  if (vm["tre-floor"].as<double>() >= 0) base.tre_floor_mm = vm["tre-floor"].as<double>();

  // The scenes and their models, built once.
  struct Prepared {
    registration::SkullScene scene;
    std::shared_ptr<const registration::SurfaceModel> model;
    registration::Cloud samples;
  };
  std::vector<Prepared> scenes;
  std::map<std::string, std::vector<size_t>> by_kind;
  try {
    const std::string mesh = vm["mesh"].as<std::string>();
    auto add = [&](registration::SkullScene s) {
      Prepared p{std::move(s), nullptr, {}};
      p.model = registration::SurfaceModel::from_mesh(*p.scene.mesh, 1.0);
      p.model->build_grids();  // as craniod's model cache does: not inside a view's time
      if (method != "robust") p.samples = registration::sample_surface(*p.scene.mesh, 1.0, 1);
      by_kind[p.scene.kind].push_back(scenes.size());
      scenes.push_back(std::move(p));
    };
    for (const auto& k : kinds) {
      if (by_kind.count(k)) continue;
      if (k == "real") add(registration::real_skull_scene(mesh));
      if (k == "ellipsoid") add(registration::ellipsoid_scene());
      if (k == "ct")
        add(registration::ct_scene(vm["ct"].as<std::string>(), vm["ct-iso-hu"].as<double>()));
      if (k == "anatomical")
        for (int i = 1; i <= vm["anatomical-skulls"].as<int>(); ++i)
          add(registration::anatomical_scene(mesh, seed + uint64_t(i)));
      if (k == "vault")
        for (int i = 1; i <= vm["anatomical-skulls"].as<int>(); ++i)
          add(registration::vault_scene(mesh, seed + uint64_t(i)));
    }
  } catch (const std::exception& e) {
    std::cerr << "cranio-registration-eval: error: " << e.what() << "\n";
    return 1;
  }

  std::vector<Outcome> out(static_cast<size_t>(views));
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i; (i = next++) < views;) {
      std::mt19937_64 rng(seed + uint64_t(i));
      const auto& list = by_kind.at(kinds[size_t(i) % kinds.size()]);
      const Prepared& p = scenes[list[size_t(i / int(kinds.size())) % list.size()]];
      Outcome& o = out[size_t(i)];
      o.skull = p.scene.name;
      o.kind = p.scene.kind;
      auto camera =
          vm.count("kinect") ? registration::DepthCamera{} : registration::hd_depth_camera();
      camera.noise_mm_per_m2 = vm["noise"].as<double>();
      registration::SkullView view;
      if (fixed_view) {
        view.window_mm = p.scene.outer_point_mm(Eigen::Vector3d::UnitZ());
        view.T_camera_model = registration::look_at(view.window_mm, *fixed_view, 600);
        view.cloud_mm =
            registration::simulate_depth_view(*p.scene.mesh, view.T_camera_model, camera, rng());
      } else {
        view = registration::draw_view(p.scene, camera, {}, rng);
      }
      const Eigen::Isometry3d truth = view.T_camera_model.inverse();
      const Eigen::Isometry3d guess =
          registration::perturbed_about(truth, view.window_mm, guess_mm, guess_deg, rng);
      o.guess_mm = registration::error_at_mm(guess, truth, view.window_mm);
      o.guess_deg = Eigen::AngleAxisd((guess * truth.inverse()).linear()).angle() * 180 / M_PI;
      o.points = view.cloud_mm.size();
      registration::ModelRegistrationOptions mo = base;
      if (!global) mo.base.initial = guess;
      mo.base.tre_point_mm = view.window_mm;
      mo.base.seed = seed + uint64_t(i);
      try {
        const auto r = method == "robust"
                           ? registration::register_to_model(*p.model, view.cloud_mm, mo)
                           : registration::register_surface(view.cloud_mm, p.samples, mo.base);
        o.error_mm = registration::error_at_mm(r.T_target_source, truth, view.window_mm);
        o.tre_mm = r.tre_mm;
        o.tre_cov_mm = r.tre_covariance_mm;
        o.tre_spread_mm = r.tre_spread_mm;
        o.fitness = r.fitness;
        o.observability = r.observability;
        o.fine_ms = r.fine_ms;
        o.total_ms = r.total_ms;
        o.iterations = r.fine_iterations;
        o.starts = r.fine_starts;
        o.probes = r.basin_probes;
        o.acceptable = registration::acceptance_warnings(r).empty();
      } catch (const std::exception& e) {
        o.failed = true;
        o.failure = e.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < vm["threads"].as<int>(); ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();

  if (vm.count("jsonl")) {
    std::ofstream f(vm["jsonl"].as<std::string>());
    for (size_t i = 0; i < out.size(); ++i) {
      const Outcome& o = out[i];
      f << json{{"view", i},
                {"seed", seed + i},
                {"skull", o.skull},
                {"kind", o.kind},
                {"points", o.points},
                {"guess_mm", o.guess_mm},
                {"guess_deg", o.guess_deg},
                {"error_mm", o.error_mm},
                {"tre_mm", o.tre_mm},
                {"tre_covariance_mm", o.tre_cov_mm},
                {"tre_spread_mm", o.tre_spread_mm},
                {"fitness", o.fitness},
                {"observability", o.observability},
                {"acceptable", o.acceptable},
                {"fine_ms", o.fine_ms},
                {"total_ms", o.total_ms},
                {"iterations", o.iterations},
                {"starts", o.starts},
                {"probes", o.probes},
                {"failed", o.failed},
                {"failure", o.failure}}
               .dump()
        << "\n";
    }
  }
  const std::map<std::string, std::string> colours = {{"real", "#1f77b4"},
                                                      {"anatomical", "#2ca02c"},
                                                      {"vault", "#ff7f0e"},
                                                      {"ellipsoid", "#9467bd"},
                                                      {"ct", "#8c564b"}};
  auto write_svg = [&](const std::string& file, bool calibration) {
    std::vector<plot::ScatterSeries> series;
    for (const auto& [kind, list] : by_kind) {
      plot::ScatterSeries ok{kind, colours.at(kind), {}};
      plot::ScatterSeries flagged{kind + ", unacceptable", "#999", {}};
      for (const auto& o : out) {
        if (o.kind != kind || o.failed) continue;
        const double x = calibration ? o.error_mm : std::max(o.guess_mm, o.guess_deg);
        const double y = calibration ? o.tre_mm : o.error_mm;
        (o.acceptable ? ok : flagged).points.emplace_back(x, y);
      }
      series.push_back(ok);
      if (!flagged.points.empty()) series.push_back(flagged);
    }
    plot::ScatterOptions so;
    so.log_y = true;
    if (calibration) {
      so.title = "TRE estimate against the true error at the window (" + method + ")";
      so.x_label = "true error at the window, mm";
      so.y_label = "estimated TRE, mm";
      so.log_x = true;
      so.x_min = 0.005, so.x_max = 100, so.y_min = 0.005, so.y_max = 100;
      so.diagonals = {{1.0, "estimate = true"}, {3.0, "3 × true"}};
      so.horizontals = {{2.0, "acceptable below 2 mm"}};
    } else {
      so.title = "Basin: error at the window after registration against the guess (" + method + ")";
      so.x_label = "guess: the larger of its error at the window (mm) and its turn (°)";
      so.y_label = "error at the window after, mm";
      so.x_min = 0, so.x_max = std::max(1.0, std::max(guess_mm, guess_deg));
      so.y_min = 0.005, so.y_max = 100;
      so.horizontals = {{0.5, "0.5 mm"}, {2.0, "2 mm"}};
    }
    std::ofstream f(file);
    f << plot::scatter_svg(series, so);
    if (!f) throw std::runtime_error("cannot write " + file);
  };
  try {
    if (vm.count("svg-basin")) write_svg(vm["svg-basin"].as<std::string>(), false);
    if (vm.count("svg-calibration")) write_svg(vm["svg-calibration"].as<std::string>(), true);
  } catch (const std::exception& e) {
    std::cerr << "cranio-registration-eval: error: " << e.what() << "\n";
    return 1;
  }
  json report = {
      {"method", method},
      {"seed", seed},
      {"guess", {{"mm", guess_mm}, {"deg", guess_deg}}},
      {"tre", {{"covariance_gain", base.tre_covariance_gain}, {"floor_mm", base.tre_floor_mm}}}};
  std::vector<const Outcome*> every;
  for (const auto& o : out) every.push_back(&o);
  report["all"] = summary(every);
  for (const auto& [kind, list] : by_kind) {
    std::vector<const Outcome*> these;
    for (const auto& o : out)
      if (o.kind == kind) these.push_back(&o);
    report[kind] = summary(these);
  }
  std::cout << report.dump(2) << "\n";
  return 0;
}
