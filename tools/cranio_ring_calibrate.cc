// cranio-ring-calibrate: the spindle's thin-plate ring calibration from plate recordings of
// known thickness (perception/ring_calibration.h), as executor parameters.
//
//   cranio-ring-calibrate --data DIR [--harmonic 4] [--json]
//
// DIR holds .crec plate recordings (`cranio-sim plates`, or a real plate milled straight down
// with its layers_mm, spindle_rpm and audio_rate_hz in the metadata). Prints the fit and the
// executor_params a session takes it as: {"ring_gain_at_0": …, "ring_decay_mm": …}.
#include <algorithm>
#include <boost/program_options.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "perception/ring_calibration.h"
#include "recording/recording.h"

namespace po = boost::program_options;
using namespace cranio;

int main(int argc, char** argv) {
  po::options_description opts("cranio-ring-calibrate [options]");
  opts.add_options()("help,h", "this help")("data", po::value<std::string>(),
                                            "folder of plate .crec recordings of known thickness")(
      "harmonic", po::value<int>()->default_value(4), "the spindle's resonance harmonic")(
      "json", "print the result as JSON only");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    if (!vm.count("data")) throw po::error("--data is required");
    if (vm["harmonic"].as<int>() < 2 || vm["harmonic"].as<int>() > 9)
      throw po::error("--harmonic must be in [2, 9]");
  } catch (const po::error& e) {
    std::cerr << "cranio-ring-calibrate: " << e.what() << "\n" << opts;
    return 2;
  }
  try {
    const std::filesystem::path dir = vm["data"].as<std::string>();
    if (!std::filesystem::is_directory(dir))
      throw std::invalid_argument("--data " + dir.string() + " is not a folder");
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().extension() == ".crec") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw std::invalid_argument("no .crec recordings in " + dir.string());
    std::vector<recording::Recording> plates;
    for (const auto& f : files) {
      try {
        plates.push_back(recording::read(f));
      } catch (const std::exception& e) {
        throw std::invalid_argument(f.filename().string() + ": " + e.what());
      }
    }
    perception::RingCalibrationOptions o;
    o.harmonic = vm["harmonic"].as<int>();
    perception::RingCalibration c;
    try {
      c = perception::fit_ring_calibration(plates, o);
    } catch (const std::invalid_argument& e) {
      // The fit names recordings by their index in the sorted folder: name the file instead.
      std::string what = e.what();
      for (size_t i = 0; i < files.size(); ++i) {
        const std::string tag = "plate recording " + std::to_string(i) + ":";
        if (what.rfind(tag, 0) == 0) what = files[i].filename().string() + what.substr(tag.size());
      }
      throw std::invalid_argument(what);
    }
    const nlohmann::json params = {{"ring_gain_at_0", c.gain_at_0}, {"ring_decay_mm", c.decay_mm}};
    if (vm.count("json")) {
      std::cout << nlohmann::json{{"executor_params", params},
                                  {"plates", c.plates},
                                  {"cycles", c.cycles},
                                  {"rms_mm", c.rms_mm}}
                       .dump(2)
                << "\n";
      return 0;
    }
    std::printf(
        "ring calibration on %d plates, %d cutting cycles: excess = %.1f x idle x "
        "exp(-left / %.3f mm), rms %.3f mm as bone left\n",
        c.plates, c.cycles, c.gain_at_0, c.decay_mm, c.rms_mm);
    std::cout << "executor_params: " << params.dump() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "cranio-ring-calibrate: " << e.what() << "\n";
    return 1;
  }
}
