// cranio-eval: scores perception models and the force-drop baseline on held-out recordings,
// with and without the ABF, through the same engine the plugin runs.
//
//   cranio-eval --data DIR --model [LABEL=]MODEL.cpm [--model …] [--out DIR] [--json]
//
// Prints a table in the paper's form (Markdown); --out also writes table.md, results.json and
// SVG figures (a confusion matrix per detector, one trial's posterior over time).
#include <boost/program_options.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "perception/evaluate.h"
#include "plot/perception_plot.h"
#include "recording/recording.h"

namespace po = boost::program_options;
using namespace cranio;
using namespace cranio::perception;

namespace {

std::string pct(double x) {
  if (std::isnan(x)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", 100 * x);
  return b;
}

std::string ms(const DelayStats& d, bool with_sd) {
  if (d.n == 0) return "–";
  char b[64];
  if (with_sd)
    std::snprintf(b, sizeof b, "%.0f ± %.0f", 1000 * d.mean_s, 1000 * d.sd_s);
  else
    std::snprintf(b, sizeof b, "%.0f", 1000 * d.median_s);
  return b;
}

struct Row {
  std::string label;
  bool abf;
  Scores s;
};

std::string table(const std::vector<Row>& rows) {
  std::ostringstream o;
  o << "| detector | ABF | accuracy % | breakthrough acc. % | air | outer cort. | cancellous | "
       "inner cort. "
       "| breakthrough | delay outer ms | delay canc. ms | delay inner ms | delay BT ms (mean ± "
       "sd) "
       "| BT median ms | BT p95 ms | premature trials | missed BT |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    const auto& s = r.s;
    const bool layers = s.layer_aware;
    char p95[32];
    std::snprintf(p95, sizeof p95, "%.0f", 1000 * s.delay[kBreak].p95_s);
    o << "| " << r.label << " | " << (r.abf ? "yes" : "no") << " | "
      << (layers ? pct(s.accuracy) : "–") << " | " << pct(s.breakthrough_accuracy);
    for (int c = 0; c < kNumStates; ++c)
      o << " | " << (layers || c == kBreak ? pct(s.class_accuracy[size_t(c)]) : "–");
    for (int k = 1; k < kBreak; ++k) o << " | " << (layers ? ms(s.delay[size_t(k)], true) : "–");
    o << " | " << ms(s.delay[kBreak], true) << " | " << ms(s.delay[kBreak], false) << " | "
      << (s.delay[kBreak].n ? p95 : "–") << " | " << s.premature_trials << "/" << s.trials << " | "
      << s.missed_breakthrough << " |\n";
  }
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts("cranio-eval --data DIR --model [LABEL=]MODEL.cpm [options]");
  // clang-format off
  opts.add_options()
      ("help,h", "this help")
      ("data", po::value<std::string>(), "folder of held-out labelled .crec recordings")
      ("model", po::value<std::vector<std::string>>()->multitoken(), "model file, optionally LABEL=FILE (repeatable)")
      ("out,o", po::value<std::string>(), "folder for table.md, results.json and SVG figures")
      ("plot-trial", po::value<int>()->default_value(0), "index of the trial drawn over time")
      ("replay", "re-run the first --model on live recordings (cycles with a perception state) and compare its states with the recorded ones")
      ("json", "print the results as JSON instead of the table");
  // clang-format on
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    if (!vm.count("data")) throw po::error("--data is required");
    if (!vm.count("model")) throw po::error("at least one --model is required");
  } catch (const po::error& e) {
    std::cerr << "cranio-eval: " << e.what() << "\n" << opts;
    return 2;
  }
  if (vm.count("replay")) {
    try {
      const ModelFile model = read_model(vm["model"].as<std::vector<std::string>>().front());
      if (model_kind(model) != "cma") throw std::invalid_argument("--replay needs a CMA model");
      std::vector<std::filesystem::path> files;
      for (const auto& e : std::filesystem::directory_iterator(vm["data"].as<std::string>()))
        if (e.path().extension() == ".crec") files.push_back(e.path());
      std::sort(files.begin(), files.end());
      if (files.empty()) throw std::invalid_argument("no .crec recordings in --data");
      nlohmann::json out = nlohmann::json::array();
      bool all_equal = true;
      std::cout << "| recording | compared cycles | agreement % | recorded breakthrough cycle | "
                   "replayed |\n|---|---|---|---|---|\n";
      for (const auto& f : files) {
        const auto r = replay_recording(model, recording::read(f), f.filename().string());
        const size_t compared = r.compared, equal = r.equal;
        const long recorded_bt = r.recorded_breakthrough_cycle,
                   replayed_bt = r.replayed_breakthrough_cycle;
        all_equal &= equal == compared;
        std::cout << "| " << f.filename().string() << " | " << compared << " | "
                  << pct(compared ? double(equal) / double(compared) : 0) << " | " << recorded_bt
                  << " | " << replayed_bt << " |\n";
        out.push_back({{"recording", f.filename().string()},
                       {"compared", compared},
                       {"equal", equal},
                       {"recorded_breakthrough_cycle", recorded_bt},
                       {"replayed_breakthrough_cycle", replayed_bt}});
      }
      if (vm.count("json")) std::cout << out.dump(2) << "\n";
      return all_equal ? 0 : 3;
    } catch (const std::exception& e) {
      std::cerr << "cranio-eval: error: " << e.what() << "\n";
      return 1;
    }
  }
  try {
    const FeatureConfig features;
    const auto trials = load_trials(vm["data"].as<std::string>(), features);
    const std::filesystem::path out = vm.count("out") ? vm["out"].as<std::string>() : "";
    if (!out.empty()) std::filesystem::create_directories(out);
    const size_t plot_trial = static_cast<size_t>(std::max(0, vm["plot-trial"].as<int>()));
    if (plot_trial >= trials.size())
      throw std::invalid_argument("--plot-trial is past the last trial");
    std::vector<Row> rows;
    nlohmann::json results = {{"trials", trials.size()},
                              {"data", vm["data"].as<std::string>()},
                              {"detectors", nlohmann::json::array()}};
    for (const auto& spec : vm["model"].as<std::vector<std::string>>()) {
      const auto eq = spec.find('=');
      const std::filesystem::path file = eq == std::string::npos ? spec : spec.substr(eq + 1);
      const std::string label = eq == std::string::npos ? file.stem().string() : spec.substr(0, eq);
      const ModelFile model = read_model(file);
      if (model.meta.contains("features")) {
        const std::string why = FeatureConfig::from_json(model.meta["features"]).mismatch(features);
        if (!why.empty()) throw std::invalid_argument(file.string() + ": " + why);
      }
      const std::string kind = model_kind(model);
      const auto runs = run_detector(model, trials, abf_params(model));
      std::vector<std::vector<int>> raw, filtered;
      for (const auto& r : runs) {
        raw.push_back(r.raw_state);
        filtered.push_back(r.abf_state);
      }
      const bool layers = kind == "cma";
      rows.push_back({label, false, score(trials, raw, layers)});
      nlohmann::json entry = {{"label", label},
                              {"file", file.string()},
                              {"kind", kind},
                              {"without_abf", rows.back().s.to_json()}};
      if (kind == "cma") {
        rows.push_back({label, true, score(trials, filtered, true)});
        entry["with_abf"] = rows.back().s.to_json();
        entry["modalities"] = model.meta["net"]["modalities"];
      }
      results["detectors"].push_back(entry);
      if (!out.empty()) {
        std::ofstream(out / ("confusion-" + label + ".svg"))
            << plot::confusion_svg(rows.back().s, label + (kind == "cma" ? " with ABF" : ""));
        std::ofstream(out / ("trial-" + label + ".svg")) << plot::posterior_svg(
            trials[plot_trial], runs[plot_trial], label + ": " + trials[plot_trial].name);
      }
    }
    const std::string text = table(rows);
    if (!out.empty()) {
      std::ofstream(out / "table.md") << text;
      std::ofstream(out / "results.json") << results.dump(2) << "\n";
    }
    if (vm.count("json"))
      std::cout << results.dump(2) << "\n";
    else
      std::cout << text;
  } catch (const std::exception& e) {
    std::cerr << "cranio-eval: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
