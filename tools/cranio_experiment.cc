// cranio-experiment: the paper's executor comparison on seeded, randomised simulated
// craniotomies. Each trial draws a skull, a window (radius, position), a feed, a registration
// error (≤ 2 mm, ≤ 2°), a CT thickness bias (±1 mm) and maybe a skull shift; every executor
// runs the same draws. Perception is the shipped craniotomy model (plates + spirals) with its
// ABF, another model file, or "oracle" (the truth label 30 ms late) to judge the executors alone.
//
//   cranio-experiment [--trials N] [--seed S] [--executors projection,stop,open_loop]
//                     [--perception oracle|MODEL.cpm] [--radius-min R] [--radius-max R] [--json]
//                     [--skull phantom|anatomical|FILE.mha] [--skulls K] [--skull-seed S]
// --skull anatomical: K anatomical phantoms (seeds S..S+K−1, S = 1 unless given; each CT made
// once), window sites over
// their vaults where a surgeon would accept one; FILE: a CT's bone (--iso-hu).
#include <algorithm>
#include <array>
#include <boost/program_options.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "perception/cma_pipeline.h"
#include "perception/evaluate.h"
#include "recording/recording.h"
#include "simulation/spiral_trial.h"

namespace po = boost::program_options;
using namespace cranio;

namespace {

struct Draw {
  uint64_t seed;
  double radius_mm, v_set_mm_s, bias_mm;
  Eigen::Isometry3d T_model_true;
  Eigen::Vector3d shift_mm;
  double shift_at_s;
};

Draw draw(uint64_t seed, double r_min, double r_max) {
  std::mt19937_64 rng(seed * 7919 + 17);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  Draw d;
  d.seed = seed;
  d.radius_mm = r_min + (r_max - r_min) * u(rng);
  d.v_set_mm_s = 1.5 + 1.0 * u(rng);
  d.bias_mm = -1 + 2 * u(rng);
  Eigen::Vector3d t(g(rng), g(rng), g(rng)), axis(g(rng), g(rng), g(rng));
  t = t.normalized() * 2.0 * u(rng);
  d.T_model_true = Eigen::Isometry3d::Identity();
  d.T_model_true.linear() =
      Eigen::AngleAxisd(2.0 * M_PI / 180 * u(rng), axis.normalized()).toRotationMatrix();
  d.T_model_true.translation() = t;
  d.shift_mm = Eigen::Vector3d::Zero();
  d.shift_at_s = -1;
  if (u(rng) < 0.3) {  // a third of the trials: the head moves 0.3–0.8 mm sideways and down
    d.shift_mm =
        Eigen::Vector3d(g(rng), g(rng), -std::abs(g(rng))).normalized() * (0.3 + 0.5 * u(rng));
    d.shift_at_s = 20 + 60 * u(rng);
  }
  return d;
}

simulation::PerceptionFn make_perception(const std::string& spec,
                                         const perception::ModelFile* model) {
  if (spec == "oracle" || spec == "local-oracle") {
    // The truth label 30 ms late; "local-oracle" reports the breakthrough only where the tip is
    // through the bone (after the first exposure, elsewhere inner cortical): the per-arc
    // signal completion by sensing needs, which no trained network gives yet.
    const bool local = spec == "local-oracle";
    auto history = std::make_shared<std::vector<int>>();
    return [history, local](const simulation::CycleSensing& s) {
      int label = s.truth_label;
      if (local && label == 4 && !s.tip_through) label = 3;
      history->push_back(label);
      return history->size() > 3 ? (*history)[history->size() - 4] : 0;
    };
  }
  struct State {
    perception::CmaPipeline pipeline;
    std::vector<double> wrench;
    explicit State(const perception::ModelFile& m)
        : pipeline(m, perception::FeatureConfig::from_json(m.meta.at("features")),
                   perception::abf_params(m)) {}
  };
  auto st = std::make_shared<State>(*model);
  return [st](const simulation::CycleSensing& s) {
    st->wrench.clear();
    for (int k = 0; k < s.wrench_count; ++k)
      st->wrench.insert(st->wrench.end(), s.wrench[k].begin(), s.wrench[k].end());
    perception::CycleSamples cs;
    cs.wrench = st->wrench.data();
    cs.wrench_count = static_cast<size_t>(s.wrench_count);
    cs.audio = s.audio->data();
    cs.audio_count = s.audio->size();
    cs.progress = s.progress;
    cs.T_base_tcp = s.T_base_tcp;
    if (s.rearm) st->pipeline.rearm();
    const int state = st->pipeline.step(cs);
    simulation::PerceptionReading r(state, st->pipeline.raw()[4]);
    r.rearmed = s.rearm;
    return r;
  };
}

struct Outcome {
  std::string executor;
  Draw d;
  simulation::SpiralTruth truth;
  std::string error;
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / double(v.size());
}
// The q-quantile (0…1) by linear interpolation between order statistics; NaN when empty.
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double x = q * double(v.size() - 1);
  const size_t i = size_t(std::floor(x)), j = std::min(v.size() - 1, i + 1);
  return v[i] + (x - double(i)) * (v[j] - v[i]);
}
double sd(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() > 1 ? std::sqrt(s / double(v.size() - 1)) : 0;
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts("cranio-experiment [options]");
  // clang-format off
  opts.add_options()
      ("help,h", "this help")
      ("trials,n", po::value<int>()->default_value(100), "trials per executor")
      ("seed", po::value<uint64_t>()->default_value(1), "seed of the first trial")
      ("executors", po::value<std::string>()->default_value("projection,stop,open_loop"), "comma-separated")
      ("perception", po::value<std::string>()->default_value(CRANIO_DEFAULT_MODEL), "oracle, local-oracle (per-arc truth), or a .cpm model file")
      ("radius-min", po::value<double>()->default_value(5.0), "smallest window radius, mm")
      ("radius-max", po::value<double>()->default_value(10.0), "largest window radius, mm")
      ("skull", po::value<std::string>()->default_value("phantom"), "phantom, anatomical, or a CT file")
      ("skulls", po::value<int>()->default_value(10), "anatomical: how many different skulls")
      ("skull-seed", po::value<uint64_t>()->default_value(1), "anatomical: the first skull's seed (training data on skulls the evaluation never sees)")
      ("iso-hu", po::value<double>()->default_value(300.0), "a CT file's bone threshold")
      ("template", po::value<std::string>()->default_value(CRANIO_DEFAULT_SKULL_MESH), "the anatomical phantoms' outer surface")
      ("pitch", po::value<double>()->default_value(0.5), "depth per turn, mm")
      ("threads", po::value<int>()->default_value(2), "trials run side by side")
      ("urdf", po::value<std::string>()->default_value(CRANIO_DEFAULT_URDF), "robot description")
      ("record", po::value<std::string>(), "folder: write each trial's recording there (<executor>-<seed>.crec)")
      ("json", "print every trial and the summary as JSON")
      ("sensed-completion", "closed-loop executors: completion by sensing per arc (off by default)")
      ("background", po::value<std::string>(), "WAV of room noise mixed into the sound of some trials")
      ("background-fraction", po::value<double>()->default_value(0.3), "--background: the share of trials that hear it (drawn per seed)")
      ("extra-depth", po::value<double>(), "the executors' extra_depth_mm: how far below T_aux (or T_mod) the passes may go")
      ("executor-params", po::value<std::string>(), "JSON object of further executor parameters (docs/execution.md), e.g. '{\"completion_depth_mm\": 1}'")
      ("scan-truth", "anatomical: mill the synthetic CT's columns as the bone (as before 2026-12-24) instead of the phantom's own anatomy")
      ("tip-on-contour", "plans without the ball's clearance: the tip on the inner contour, as the paper")
      ("local-labels", "--record: label each cycle with the local truth (4 only where the tip is through), for DAgger")
      ("out", po::value<std::string>(), "also write that JSON to this file (the table still prints)");
  // clang-format on
  po::variables_map vm;
  std::vector<execution::Strategy> executors;
  nlohmann::json executor_params = nlohmann::json::object();
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    if (vm["trials"].as<int>() < 1) throw po::error("--trials must be at least 1");
    if (!(vm["radius-min"].as<double>() >= 2 &&
          vm["radius-max"].as<double>() >= vm["radius-min"].as<double>()))
      throw po::error("need 2 <= --radius-min <= --radius-max");
    if (vm.count("extra-depth") &&
        !(vm["extra-depth"].as<double>() >= 0 && vm["extra-depth"].as<double>() <= 5))
      throw po::error("--extra-depth must be in [0, 5] mm");
    if (!(vm["background-fraction"].as<double>() >= 0 &&
          vm["background-fraction"].as<double>() <= 1))
      throw po::error("--background-fraction must be in [0, 1]");
    if (vm.count("executor-params")) {
      executor_params = nlohmann::json::parse(vm["executor-params"].as<std::string>(), nullptr,
                                              /*allow_exceptions=*/false);
      if (executor_params.is_discarded() || !executor_params.is_object())
        throw po::error("--executor-params must be a JSON object");
      try {
        execution::ExecutorParams::from_json(executor_params);
      } catch (const std::invalid_argument& e) {
        throw po::error(std::string("--executor-params: ") + e.what());
      }
    }
    std::stringstream list(vm["executors"].as<std::string>());
    for (std::string name; std::getline(list, name, ',');)
      executors.push_back(execution::strategy_from_string(name));
  } catch (const std::exception& e) {
    std::cerr << "cranio-experiment: " << e.what() << "\n" << opts;
    return 2;
  }
  try {
    const std::string spec = vm["perception"].as<std::string>();
    std::unique_ptr<perception::ModelFile> model;
    if (spec != "oracle" && spec != "local-oracle") {
      model = std::make_unique<perception::ModelFile>(perception::read_model(spec));
      if (perception::model_kind(*model) != "cma")
        throw std::invalid_argument(spec + " is not a CMA model");
    }
    const int n = vm["trials"].as<int>();
    // The skulls, made once each (an anatomical phantom's CT takes seconds), in parallel.
    const std::string skull_spec = vm["skull"].as<std::string>();
    std::vector<std::shared_ptr<const simulation::TrialSkull>> skulls;
    if (skull_spec != "phantom") {
      const int k = skull_spec == "anatomical" ? std::max(1, vm["skulls"].as<int>()) : 1;
      skulls.resize(size_t(k));
      std::vector<std::thread> makers;
      std::mutex error_mutex;
      std::string error;
      for (int t = 0; t < std::max(1, vm["threads"].as<int>()); ++t)
        makers.emplace_back([&, t] {
          for (int i = t; i < k; i += std::max(1, vm["threads"].as<int>())) try {
              skulls[size_t(i)] = simulation::TrialSkull::make(
                  skull_spec, vm["skull-seed"].as<uint64_t>() + uint64_t(i),
                  vm["template"].as<std::string>(), vm["iso-hu"].as<double>());
            } catch (const std::exception& e) {
              std::lock_guard lock(error_mutex);
              error = e.what();
            }
        });
      for (auto& m : makers) m.join();
      if (!error.empty()) throw std::invalid_argument("--skull " + skull_spec + ": " + error);
    }
    std::vector<Outcome> outcomes;
    for (auto s : executors)
      for (int i = 0; i < n; ++i)
        outcomes.push_back({execution::to_string(s),
                            draw(vm["seed"].as<uint64_t>() + uint64_t(i),
                                 vm["radius-min"].as<double>(), vm["radius-max"].as<double>()),
                            {},
                            {}});
    std::mutex m;
    size_t next = 0, done = 0;
    auto worker = [&] {
      for (;;) {
        size_t i;
        {
          std::lock_guard lock(m);
          if (next >= outcomes.size()) return;
          i = next++;
        }
        Outcome& o = outcomes[i];
        simulation::SpiralTrialParams p;
        p.seed = o.d.seed;
        p.radius_mm = o.d.radius_mm;
        p.depth_per_turn_mm = vm["pitch"].as<double>();
        p.v_set_mm_s = o.d.v_set_mm_s;
        p.urdf = vm["urdf"].as<std::string>();
        p.strategy = execution::strategy_from_string(o.executor);
        p.sensed_completion = vm.count("sensed-completion") > 0;
        p.local_labels = vm.count("local-labels") > 0;
        p.ball_clearance = vm.count("tip-on-contour") == 0;
        p.scan_truth = vm.count("scan-truth") > 0;
        if (vm.count("extra-depth")) p.extra_depth_mm = vm["extra-depth"].as<double>();
        p.executor_params = executor_params;
        // Room noise in a seeded share of the trials (the same trials for every executor).
        std::mt19937_64 noise_rng(o.d.seed * 104729 + 3);
        if (vm.count("background") && std::uniform_real_distribution<double>(0, 1)(noise_rng) <
                                          vm["background-fraction"].as<double>())
          p.background_wav = vm["background"].as<std::string>();
        p.perception = make_perception(spec, model.get());
        p.T_model_true = o.d.T_model_true;
        p.skull_shift_mm = o.d.shift_mm;
        p.skull_shift_at_s = o.d.shift_at_s;
        p.truth_thickness_bias_mm = o.d.bias_mm;
        if (!skulls.empty()) p.skull = skulls[o.d.seed % skulls.size()];
        try {
          const auto rec = simulation::simulate_spiral_trial(p, &o.truth);
          if (vm.count("record")) {
            const std::filesystem::path dir = vm["record"].as<std::string>();
            std::filesystem::create_directories(dir);
            recording::write(dir / (o.executor + "-" + std::to_string(o.d.seed) + ".crec"), rec);
          }
        } catch (const std::exception& e) {
          o.error = e.what();
        }
        std::lock_guard lock(m);
        std::fprintf(stderr, "\r%zu/%zu trials   ", ++done, outcomes.size());
      }
    };
    std::vector<std::thread> pool;
    for (int t = 0; t < std::max(1, vm["threads"].as<int>()); ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
    std::fprintf(stderr, "\n");

    nlohmann::json summary = nlohmann::json::array(), trials = nlohmann::json::array();
    std::ostringstream table, regime_table, notes;
    regime_table << "| executor | regime | cycles | tip through % | false alarms % of cycles not "
                    "through | missed % of cycles through |\n|---|---|---|---|---|---|\n";
    table
        << "| executor | trials | flap free | dural injury | premature (> 0.5 mm left) | missed | "
           "residual mm "
           "(mean ± sd) | residual max mm (mean; worst) | overshoot p99 mm | latency ms "
           "(median; p95) | time s | failures: premature / shell left / no breakthrough "
           "|\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (auto s : executors) {
      const std::string name = execution::to_string(s);
      const bool watches = s != execution::Strategy::kOpenLoop;
      int count = 0, free = 0, injury = 0, missed = 0, premature = 0, failed = 0;
      // Premature calls with more bone under the tip than a flap may keep (kFreeFlapResidualMm):
      // a call 0.1–0.4 mm early on thin, ringing bone is one the completion passes finish.
      int premature_thick = 0;
      int fail_premature = 0, fail_shell = 0, fail_none = 0, unfinished = 0;
      std::vector<double> overshoot, residual, residual_max, latency, time;
      std::array<simulation::RegimeCounts, simulation::kRegimes> regimes{};
      for (const auto& o : outcomes) {
        if (o.executor != name) continue;
        const auto& t = o.truth;
        // Declared before the dura was exposed anywhere: the executor left T_main early.
        const bool early = watches && t.detected_time_s >= 0 &&
                           (t.breakthrough_time_s < 0 || t.detected_time_s < t.breakthrough_time_s);
        const bool none = watches && t.detected_time_s < 0;
        // Why a flap stayed attached: a premature call, no breakthrough ever detected (or, open
        // loop, none made), or a breakthrough followed by a shell left somewhere on the contour.
        const std::string cause = t.flap_free || !o.error.empty()         ? ""
                                  : early                                 ? "premature"
                                  : none || (!watches && !t.dura_exposed) ? "no_breakthrough"
                                                                          : "shell_left";
        trials.push_back(
            {{"executor", name},
             {"seed", o.d.seed},
             {"radius_mm", o.d.radius_mm},
             {"v_set_mm_s", o.d.v_set_mm_s},
             {"thickness_bias_mm", o.d.bias_mm},
             {"registration_mm", o.d.T_model_true.translation().norm()},
             {"skull_shift_mm", o.d.shift_mm.norm()},
             {"error", o.error},
             {"skull", t.skull},
             {"region", t.region},
             {"truth_source", t.truth_source},
             {"window_centre_mm",
              {t.window_centre_mm.x(), t.window_centre_mm.y(), t.window_centre_mm.z()}},
             {"flap_free", t.flap_free},
             {"failure", cause},
             {"dural_injury", t.dural_injury},
             {"max_penetration_mm", t.max_penetration_mm},
             {"overshoot_mm", t.overshoot_mm},
             {"residual_mean_mm", t.residual_mean_mm},
             {"residual_max_mm", t.residual_max_mm},
             {"residual_planned_circle_max_mm", t.residual_planned_circle_max_mm},
             {"residual_profile_mm", t.residual_profile_mm},
             {"breakthrough_time_s", t.breakthrough_time_s},
             {"detected_time_s", t.detected_time_s},
             {"tip_through_time_s", t.tip_through_time_s},
             {"detected_xi", t.detected_xi},
             {"detected_delta_n_mm", t.detected_delta_n_mm},
             {"detected_bone_below_mm", std::isfinite(t.detected_bone_below_mm)
                                            ? nlohmann::json(t.detected_bone_below_mm)
                                            : nlohmann::json()},
             {"detected_label", t.detected_label},
             {"refused_calls", t.refused_calls},
             {"injury",
              t.injury_time_s < 0
                  ? nlohmann::json()
                  : nlohmann::json{{"time_s", t.injury_time_s},
                                   {"regime", simulation::regime_name(t.injury_regime)},
                                   {"pass", t.injury_pass},
                                   {"arc_offset_max_mm", t.injury_arc_offset_mm},
                                   {"ring", t.injury_ring},
                                   {"bone_below_mm", std::isfinite(t.injury_bone_below_mm)
                                                         ? nlohmann::json(t.injury_bone_below_mm)
                                                         : nlohmann::json()}}},
             {"duration_s", t.duration_s},
             {"finished", t.finished}});
        if (!o.error.empty()) {
          ++failed;
          continue;
        }
        ++count;
        free += t.flap_free;
        injury += t.dural_injury;
        overshoot.push_back(t.overshoot_mm);
        residual.push_back(t.residual_mean_mm);
        residual_max.push_back(t.residual_max_mm);
        time.push_back(t.duration_s);
        for (size_t k = 0; k < regimes.size(); ++k) regimes[k] += t.regimes[k];
        unfinished += !t.finished;
        fail_premature += cause == "premature";
        fail_shell += cause == "shell_left";
        fail_none += cause == "no_breakthrough";
        if (none)
          ++missed;
        else if (early) {
          ++premature;
          premature_thick += !(t.detected_bone_below_mm <=
                               simulation::SimCell::kFreeFlapResidualMm);  // NaN: off the bone
        } else if (watches)
          latency.push_back(1000 * (t.detected_time_s - t.breakthrough_time_s));
      }
      auto dash_or = [&](bool dash, const std::string& v) { return dash ? std::string("–") : v; };
      char row[768];
      std::snprintf(
          row, sizeof row,
          "| %s | %d%s | %d | %d | %s | %s | %.2f ± %.2f | %.2f; %.2f | %.3f | %s | %.0f | %d / "
          "%d / %d |\n",
          name.c_str(), count, failed ? (" (+" + std::to_string(failed) + " failed)").c_str() : "",
          free, injury,
          dash_or(!watches,
                  std::to_string(premature) + " (" + std::to_string(premature_thick) + ")")
              .c_str(),
          dash_or(!watches, std::to_string(missed)).c_str(), mean(residual), sd(residual),
          mean(residual_max), percentile(residual_max, 1.0), percentile(overshoot, 0.99),
          dash_or(latency.empty(), std::to_string(int(std::lround(percentile(latency, 0.5)))) +
                                       "; " +
                                       std::to_string(int(std::lround(percentile(latency, 0.95)))))
              .c_str(),
          mean(time), fail_premature, fail_shell, fail_none);
      table << row;
      if (unfinished)
        notes << name << ": " << unfinished
              << " trial(s) ended by the time limit before the executor retracted\n";
      nlohmann::json per_regime = nlohmann::json::object();
      for (int k = 0; k < simulation::kRegimes && watches; ++k) {
        const auto& c = regimes[size_t(k)];
        if (c.cycles == 0) continue;
        const char* rname = simulation::regime_name(simulation::Regime(k));
        per_regime[rname] = {{"cycles", c.cycles},
                             {"tip_through_cycles", c.through_cycles},
                             {"false_alarms", c.false_alarms},
                             {"missed", c.missed}};
        char line[256];
        std::snprintf(
            line, sizeof line, "| %s | %s | %ld | %.1f | %.2f | %.1f |\n", name.c_str(), rname,
            c.cycles, 100.0 * double(c.through_cycles) / double(c.cycles),
            100.0 * double(c.false_alarms) / double(std::max(1L, c.cycles - c.through_cycles)),
            c.through_cycles ? 100.0 * double(c.missed) / double(c.through_cycles) : 0.0);
        regime_table << line;
      }
      auto or_null = [](const std::vector<double>& v, double x) {
        return v.empty() ? nlohmann::json() : nlohmann::json(x);
      };
      summary.push_back(
          {{"executor", name},
           {"trials", count},
           {"failed", failed},
           {"flap_free", free},
           {"dural_injury", injury},
           {"overshoot_mean_mm", mean(overshoot)},
           {"overshoot_p99_mm", or_null(overshoot, percentile(overshoot, 0.99))},
           {"residual_mean_mm", mean(residual)},
           {"residual_sd_mm", sd(residual)},
           {"residual_max_mean_mm", mean(residual_max)},
           {"residual_max_worst_mm", or_null(residual_max, percentile(residual_max, 1.0))},
           {"latency_mean_ms", or_null(latency, mean(latency))},
           {"latency_median_ms", or_null(latency, percentile(latency, 0.5))},
           {"latency_p95_ms", or_null(latency, percentile(latency, 0.95))},
           {"premature", premature},
           {"premature_over_0_5_mm", premature_thick},
           {"missed", missed},
           {"time_mean_s", mean(time)},
           {"unfinished", unfinished},
           {"perception_by_regime", per_regime},
           {"failures",
            {{"premature", fail_premature},
             {"shell_left", fail_shell},
             {"no_breakthrough", fail_none}}}});
    }
    const nlohmann::json all{
        {"perception", spec},
        {"skull", skull_spec},
        {"plan", vm.count("tip-on-contour") ? "tip_on_contour" : "ball_clearance"},
        {"summary", summary},
        {"trials", trials}};
    if (vm.count("out")) {
      std::ofstream out(vm["out"].as<std::string>());
      out << all.dump(2) << "\n";
      if (!out) throw std::runtime_error("cannot write " + vm["out"].as<std::string>());
    }
    if (vm.count("json"))
      std::cout << all.dump(2) << "\n";
    else
      std::cout << "perception: " << spec << ", skull: " << skull_spec
                << ", plan: " << all["plan"].get<std::string>() << "\n\n"
                << table.str() << notes.str()
                << "\nPerception's through-signal against the local truth, per "
                << "regime:\n\n"
                << regime_table.str();
  } catch (const std::exception& e) {
    std::cerr << "cranio-experiment: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
