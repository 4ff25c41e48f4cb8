// cranio-sim: writes a labelled dataset of simulated milling trials as recordings.
//
//   cranio-sim plates --count N --out DIR [--seed S] [--background FILE] [--realtime]
//   cranio-sim plot RECORDING --out FILE.svg
//
// Trial i uses seed S + i, so a dataset is reproducible from (S, N). DIR gets one
// plate-<seed>.crec per trial and index.json with each trial's parameters and truth.
#include <boost/program_options.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "plot/trial_plot.h"
#include "recording/recording.h"
#include "simulation/plate_trial.h"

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
      ("kind", po::value<std::string>(), "what to simulate: plates (the paper's rib experiment)")
      ("count,n", po::value<int>()->default_value(10), "number of trials")
      ("seed", po::value<uint64_t>()->default_value(1), "seed of the first trial")
      ("out,o", po::value<std::string>(), "output folder")
      ("background", po::value<std::string>(), "WAV of room noise mixed into the sound")
      ("realtime", "pace each trial to wall-clock time (live demos)")
      ("input", po::value<std::string>(), "plot: the recording to draw");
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
    if (!vm.count("kind") ||
        (vm["kind"].as<std::string>() != "plates" && vm["kind"].as<std::string>() != "plot"))
      throw po::error("the first argument must be 'plates' or 'plot'");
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
  json index = {{"kind", "plates"}, {"seed", seed0}, {"count", count}, {"trials", json::array()}};
  const auto t0 = std::chrono::steady_clock::now();
  double simulated_s = 0;
  try {
    for (int i = 0; i < count; ++i) {
      simulation::PlateTrialParams p;
      p.seed = seed0 + static_cast<uint64_t>(i);
      if (vm.count("background")) p.background_wav = vm["background"].as<std::string>();
      const auto trial_start = std::chrono::steady_clock::now();
      simulation::PlateTruth truth;
      const auto rec = simulation::simulate_plate_trial(p, &truth);
      const std::string name = "plate-" + std::to_string(p.seed) + ".crec";
      recording::write(out / name, rec);
      simulated_s += truth.duration_s;
      if (vm.count("realtime"))
        std::this_thread::sleep_until(trial_start +
                                      std::chrono::duration<double>(truth.duration_s));
      index["trials"].push_back({{"file", name}, {"seed", p.seed}, {"metadata", rec.metadata}});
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
