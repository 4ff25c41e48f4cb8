// cranio-sim: writes a labelled dataset of simulated milling trials as recordings.
//
//   cranio-sim plates --count N --out DIR [--seed S] [--background FILE] [--realtime]
//   cranio-sim spirals --count N --out DIR [--seed S] [--radius R] [--pitch P] [--v-set V]
//              (open-loop spiral craniotomies on phantoms; needs --urdf or the shared iiwa14.urdf)
//   cranio-sim plot RECORDING --out FILE.svg
//
// Trial i uses seed S + i, so a dataset is reproducible from (S, N). DIR gets one
// plate-<seed>.crec per trial and index.json with each trial's parameters and truth.
#include <boost/program_options.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include "plot/trial_plot.h"
#include "recording/recording.h"
#include "simulation/plate_trial.h"
#include "simulation/spiral_trial.h"

namespace po = boost::program_options;
using nlohmann::json;
using namespace cranio;

namespace {

void progress(int done, int total, double sim_s, double wall_s) {
  const int width = 30;
  const int filled = total ? width * done / total : width;
  std::cerr << "\r[" << std::string(static_cast<size_t>(filled), '#')
            << std::string(static_cast<size_t>(width - filled), '.') << "] " << done << "/" << total
            << " trials, " << static_cast<int>(sim_s) << " s simulated, "
            << (wall_s > 0 ? sim_s / wall_s : 0) << "x real time   " << std::flush;
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts("cranio-sim plates [options]");
  // clang-format off
  opts.add_options()
      ("help,h", "this help")
      ("kind", po::value<std::string>(), "plates (the paper's rib experiment), spirals (craniotomies), plot")
      ("count,n", po::value<int>()->default_value(10), "number of trials")
      ("seed", po::value<uint64_t>()->default_value(1), "seed of the first trial")
      ("out,o", po::value<std::string>(), "output folder")
      ("background", po::value<std::string>(), "WAV of room noise mixed into the sound")
      ("realtime", "pace each trial to wall-clock time (live demos)")
      ("input", po::value<std::string>(), "plot: the recording to draw")
      ("radius", po::value<double>()->default_value(10.0), "spirals: window radius R, mm")
      ("pitch", po::value<double>()->default_value(0.5), "spirals: depth per turn P, mm")
      ("v-set", po::value<double>()->default_value(2.0), "spirals: feed before xi_safe, mm/s")
      ("urdf", po::value<std::string>()->default_value(CRANIO_DEFAULT_URDF), "spirals: robot description")
      ("vary", "spirals: vary radius, feed, CT thickness bias and registration per seed");
  // clang-format on
  po::positional_options_description pos;
  pos.add("kind", 1).add("input", 1);
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(argc, argv).options(opts).positional(pos).run(), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    const std::string kind = vm.count("kind") ? vm["kind"].as<std::string>() : "";
    if (kind != "plates" && kind != "spirals" && kind != "plot")
      throw po::error("the first argument must be 'plates', 'spirals' or 'plot'");
    if (!vm.count("out")) throw po::error("--out is required");
    if (vm["kind"].as<std::string>() == "plot") {
      if (!vm.count("input")) throw po::error("plot needs a recording");
      try {
        const auto rec = recording::read(vm["input"].as<std::string>());
        std::ofstream(vm["out"].as<std::string>()) << plot::trial_svg(rec);
      } catch (const std::exception& e) {
        std::cerr << "cranio-sim: error: " << e.what() << "\n";
        return 1;
      }
      return 0;
    }
    if (vm["count"].as<int>() < 1 || vm["count"].as<int>() > 100000)
      throw po::error("--count must be in [1, 100000]");
  } catch (const po::error& e) {
    std::cerr << "cranio-sim: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  const std::filesystem::path out = vm["out"].as<std::string>();
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    std::cerr << "cranio-sim: error: cannot create " << out << ": " << ec.message() << "\n";
    return 1;
  }
  const int count = vm["count"].as<int>();
  const uint64_t seed0 = vm["seed"].as<uint64_t>();
  const std::string kind = vm["kind"].as<std::string>();
  json index = {{"kind", kind}, {"seed", seed0}, {"count", count}, {"trials", json::array()}};
  const auto t0 = std::chrono::steady_clock::now();
  double simulated_s = 0;
  try {
    for (int i = 0; i < count; ++i) {
      const uint64_t seed = seed0 + static_cast<uint64_t>(i);
      const std::string background =
          vm.count("background") ? vm["background"].as<std::string>() : "";
      const auto trial_start = std::chrono::steady_clock::now();
      recording::Recording rec;
      double duration_s = 0;
      if (kind == "plates") {
        simulation::PlateTrialParams p;
        p.seed = seed;
        p.background_wav = background;
        simulation::PlateTruth truth;
        rec = simulation::simulate_plate_trial(p, &truth);
        duration_s = truth.duration_s;
      } else {
        simulation::SpiralTrialParams p;
        p.seed = seed;
        p.background_wav = background;
        p.radius_mm = vm["radius"].as<double>();
        p.depth_per_turn_mm = vm["pitch"].as<double>();
        p.v_set_mm_s = vm["v-set"].as<double>();
        p.v_safe_mm_s = std::min(p.v_set_mm_s, 1.0);
        p.urdf = vm["urdf"].as<std::string>();
        if (vm.count("vary")) {
          // Per-seed variety for training data: radius up to +50 %, feed ±25 %, the CT off by
          // up to ±1 mm, a registration error up to 1 mm.
          std::mt19937_64 rng(seed * 104729 + 3);
          std::uniform_real_distribution<double> u(0, 1);
          p.radius_mm *= 1 + 0.5 * u(rng);
          p.v_set_mm_s *= 0.75 + 0.5 * u(rng);
          p.v_safe_mm_s = std::min(p.v_set_mm_s, 1.0);
          p.truth_thickness_bias_mm = -1 + 2 * u(rng);
          p.T_model_true.translation() = Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
        }
        simulation::SpiralTruth truth;
        rec = simulation::simulate_spiral_trial(p, &truth);
        duration_s = truth.duration_s;
      }
      const std::string name =
          (kind == "plates" ? "plate-" : "spiral-") + std::to_string(seed) + ".crec";
      recording::write(out / name, rec);
      simulated_s += duration_s;
      if (vm.count("realtime"))
        std::this_thread::sleep_until(trial_start + std::chrono::duration<double>(duration_s));
      index["trials"].push_back({{"file", name}, {"seed", seed}, {"metadata", rec.metadata}});
      progress(i + 1, count, simulated_s,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  } catch (const std::exception& e) {
    std::cerr << "\ncranio-sim: error: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "\n";
  std::ofstream(out / "index.json") << index.dump(2) << "\n";
  return 0;
}
