// cranio-train: trains the CMA-TCN-Transformer (or tunes the force-drop baseline) on labelled
// recordings and writes one model file with everything the plugin needs to run it.
//
//   cranio-train --data DIR [--data DIR …] --out MODEL.cpm [--modalities fused|force|sound]
//                [--detector cma|threshold] [--epochs N] [--seed S] [--checkpoints DIR] …
//
// The last --val-fraction of the trials (sorted by file name) are held out for validation:
// early stopping and the ABF tuning use them, never the training loss.
#include <boost/program_options.hpp>
#include <cmath>
#include <iostream>

#include "perception/dataset.h"
#include "perception/evaluate.h"
#include "perception/train/trainer.h"
#include "simulation/plate_trial.h"

namespace po = boost::program_options;
using namespace cranio::perception;

int main(int argc, char** argv) {
  po::options_description opts("cranio-train --data DIR --out MODEL.cpm [options]");
  // clang-format off
  opts.add_options()
      ("help,h", "this help")
      ("data", po::value<std::vector<std::string>>()->multitoken(), "folder of labelled .crec recordings (repeatable)")
      ("out,o", po::value<std::string>(), "model file to write")
      ("detector", po::value<std::string>()->default_value("cma"), "cma (the network) or threshold (the force-drop baseline)")
      ("modalities", po::value<std::string>()->default_value("fused"), "fused, force or sound (the ablation)")
      ("net", po::value<std::string>()->default_value("{}"), "JSON overrides of the network sizes, e.g. '{\"d_model\":48}'")
      ("epochs", po::value<int>()->default_value(30), "most epochs")
      ("patience", po::value<int>()->default_value(4), "stop after this many epochs without a better validation loss")
      ("batch", po::value<int>()->default_value(128), "batch size")
      ("lr", po::value<double>()->default_value(2e-3), "AdamW learning rate")
      ("stride", po::value<int>()->default_value(1), "use every n-th cycle as a sample")
      ("inner-cortical-weight", po::value<double>()->default_value(2.0), "extra loss weight of inner-cortical cycles (premature breakthrough is the costly error)")
      ("dense-near-onset", po::value<double>()->default_value(0.0), "seconds around each state onset where every cycle is a sample (despite --stride)")
      ("keep-after-breakthrough", po::value<double>()->default_value(-1.0), "drop samples later than this many seconds after the breakthrough (< 0: keep all)")
      ("max-batches", po::value<int>()->default_value(0), "cap on batches per epoch (0: all)")
      ("val-fraction", po::value<double>()->default_value(0.2), "share of trials held out for validation")
      ("seed", po::value<uint64_t>()->default_value(1), "seed of initialisation and shuffling")
      ("threads", po::value<int>()->default_value(1), "libtorch threads (1: OpenMP spin-waits badly when cores are shared)")
      ("check-seeds", po::value<std::string>(), "FIRST:COUNT plate trials simulated after training; their scores are recorded in the model (meta.check) for the shipped-model test")
      ("init", po::value<std::string>(), "warm start from this CMA model (its weights and input normalisation; same network and features): a DAgger round")
      ("checkpoints", po::value<std::string>(), "folder for one model file per epoch")
      ("retune-abf", po::value<std::string>(), "re-tune the ABF of this trained model on the same validation split (no training) and write it to --out")
      ("quiet,q", "no progress bar");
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
    if (!vm.count("out")) throw po::error("--out is required");
    const std::string detector = vm["detector"].as<std::string>();
    if (detector != "cma" && detector != "threshold")
      throw po::error("--detector must be 'cma' or 'threshold'");
    const double val_fraction = vm["val-fraction"].as<double>();
    if (!(val_fraction > 0 && val_fraction < 1))
      throw po::error("--val-fraction must be in (0, 1)");
  } catch (const po::error& e) {
    std::cerr << "cranio-train: " << e.what() << "\n" << opts;
    return 2;
  }
  try {
    const FeatureConfig features;
    // Each folder is split on its own (the last --val-fraction of its trials by name), so a
    // mix of plate and spiral folders validates on both kinds.
    std::vector<Trial> trials, val;
    for (const auto& dir : vm["data"].as<std::vector<std::string>>()) {
      auto more = load_trials(dir, features);  // sorted by file name
      const size_t n_val = std::max<size_t>(
          1, static_cast<size_t>(std::ceil(vm["val-fraction"].as<double>() * double(more.size()))));
      if (more.size() < n_val + 1)
        throw std::invalid_argument(dir + ": need at least two trials (training and validation)");
      val.insert(val.end(), std::make_move_iterator(more.end() - static_cast<long>(n_val)),
                 std::make_move_iterator(more.end()));
      more.resize(more.size() - n_val);
      trials.insert(trials.end(), std::make_move_iterator(more.begin()),
                    std::make_move_iterator(more.end()));
    }
    std::cerr << "cranio-train: " << trials.size() << " training and " << val.size()
              << " validation trials\n";
    ModelFile model;
    if (vm.count("retune-abf")) {
      model = read_model(vm["retune-abf"].as<std::string>());
      if (model_kind(model) != "cma") throw std::invalid_argument("--retune-abf needs a CMA model");
      const auto runs = run_detector(model, val, AbfParams{});
      const AbfTuning tuning = tune_abf(val, runs);
      model.meta["abf"] = tuning.params.to_json();
      model.meta["abf_tuning"] = {{"candidates", tuning.candidates},
                                  {"validation", tuning.scores.to_json()}};
      std::cerr << "ABF re-tuned: validation breakthrough delay median "
                << tuning.scores.delay[kBreak].median_s * 1000 << " ms, premature "
                << tuning.scores.premature_trials << "\n";
    } else if (vm["detector"].as<std::string>() == "threshold") {
      model.meta = {{"kind", "threshold"},
                    {"features", features.to_json()},
                    {"threshold", tune_threshold(trials).to_json()},
                    {"training", {{"train_trials", trials.size()}}}};
    } else {
      nlohmann::json net_json = NetConfig{}.to_json();
      net_json["modalities"] = vm["modalities"].as<std::string>();
      net_json.update(nlohmann::json::parse(vm["net"].as<std::string>()));
      const NetConfig net = NetConfig::from_json(net_json);
      train::TrainOptions o;
      o.epochs = vm["epochs"].as<int>();
      o.patience = vm["patience"].as<int>();
      o.batch = vm["batch"].as<int>();
      o.learning_rate = vm["lr"].as<double>();
      o.stride = vm["stride"].as<int>();
      o.inner_cortical_weight = vm["inner-cortical-weight"].as<double>();
      o.dense_near_onset_s = vm["dense-near-onset"].as<double>();
      o.keep_after_breakthrough_s = vm["keep-after-breakthrough"].as<double>();
      o.max_batches_per_epoch = vm["max-batches"].as<int>();
      o.seed = vm["seed"].as<uint64_t>();
      o.threads = vm["threads"].as<int>();
      o.progress = !vm.count("quiet");
      if (vm.count("checkpoints")) o.checkpoint_dir = vm["checkpoints"].as<std::string>();
      ModelFile init;
      NetConfig net_used = net;
      if (vm.count("init")) {
        init = read_model(vm["init"].as<std::string>());
        if (model_kind(init) != "cma") throw std::invalid_argument("--init needs a CMA model");
        // The network's sizes are the initial model's unless --net overrides them.
        nlohmann::json j = init.meta.at("net");
        j.update(nlohmann::json::parse(vm["net"].as<std::string>()));
        net_used = NetConfig::from_json(j);
        o.init = &init;
      }
      auto result = train::train_network(net_used, features, trials, val, o);
      model = std::move(result.model);
      // Tune Algorithm 1 on the validation trials, through the engine that will run it.
      const auto runs = run_detector(model, val, AbfParams{});
      const AbfTuning tuning = tune_abf(val, runs);
      model.meta["abf"] = tuning.params.to_json();
      model.meta["abf_tuning"] = {{"candidates", tuning.candidates},
                                  {"validation", tuning.scores.to_json()}};
      std::cerr << "ABF tuned over " << tuning.candidates
                << " settings: validation breakthrough delay median "
                << tuning.scores.delay[kBreak].median_s * 1000 << " ms, premature "
                << tuning.scores.premature_trials << ", missed "
                << tuning.scores.missed_breakthrough << "\n";
    }
    if (vm.count("check-seeds")) {
      const std::string spec = vm["check-seeds"].as<std::string>();
      const auto colon = spec.find(':');
      if (colon == std::string::npos)
        throw std::invalid_argument("--check-seeds must be FIRST:COUNT");
      const uint64_t first = std::stoull(spec.substr(0, colon));
      const int count = std::stoi(spec.substr(colon + 1));
      std::vector<Trial> check;
      for (int i = 0; i < count; ++i) {
        cranio::simulation::PlateTrialParams p;
        p.seed = first + static_cast<uint64_t>(i);
        check.push_back(make_trial(cranio::simulation::simulate_plate_trial(p), features,
                                   "plate-" + std::to_string(p.seed)));
      }
      const auto runs =
          run_detector(model, check, model_kind(model) == "cma" ? abf_params(model) : AbfParams{});
      std::vector<std::vector<int>> states;
      nlohmann::json first_bt = nlohmann::json::array();
      for (const auto& r : runs) {
        states.push_back(r.abf_state.empty() ? r.raw_state : r.abf_state);
        const auto it = std::find(states.back().begin(), states.back().end(), int(kBreak));
        first_bt.push_back(it == states.back().end() ? -1 : it - states.back().begin());
      }
      const Scores s = score(check, states, model_kind(model) == "cma");
      model.meta["check"] = {{"first_seed", first},
                             {"count", count},
                             {"accuracy", s.accuracy},
                             {"breakthrough_accuracy", s.breakthrough_accuracy},
                             {"first_breakthrough_cycle", first_bt}};
    }
    nlohmann::json names = nlohmann::json::array();
    for (const auto& t : trials) names.push_back(t.name);
    model.meta["training"]["trials"] = names;
    names = nlohmann::json::array();
    for (const auto& t : val) names.push_back(t.name);
    model.meta["training"]["validation_trials"] = names;
    model.meta["version"] = 1;
    write_model(vm["out"].as<std::string>(), model);
    std::cerr << "wrote " << vm["out"].as<std::string>() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "cranio-train: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
