// The models in models/ load, fit this build's features, and still score what they scored
// when cranio-train wrote them (meta.check: a few plate trials from seeds never used in
// training or evaluation, simulated here again).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "perception/evaluate.h"
#include "simulation/plate_trial.h"

namespace cranio::perception {
namespace {

class ShippedModel : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedModel, MatchesItsRecordedScores) {
  const ModelFile model = read_model(std::string(CRANIO_MODEL_DIR) + "/" + GetParam());
  const FeatureConfig features;
  EXPECT_EQ(FeatureConfig::from_json(model.meta.at("features")).mismatch(features), "");
  ASSERT_TRUE(model.meta.contains("check")) << "trained without --check-seeds";
  const auto& check = model.meta["check"];
  std::vector<Trial> trials;
  for (int i = 0; i < check["count"].get<int>(); ++i) {
    simulation::PlateTrialParams p;
    p.seed = check["first_seed"].get<uint64_t>() + static_cast<uint64_t>(i);
    trials.push_back(make_trial(simulation::simulate_plate_trial(p), features, "check"));
  }
  const bool cma = model_kind(model) == "cma";
  const auto runs = run_detector(model, trials, cma ? abf_params(model) : AbfParams{});
  std::vector<std::vector<int>> states;
  for (size_t i = 0; i < runs.size(); ++i) {
    states.push_back(cma ? runs[i].abf_state : runs[i].raw_state);
    const auto it = std::find(states.back().begin(), states.back().end(), int(kBreak));
    const long first = it == states.back().end() ? -1 : it - states.back().begin();
    EXPECT_NEAR(first, check["first_breakthrough_cycle"][i].get<long>(), 1) << "trial " << i;
  }
  const Scores s = score(trials, states, cma);
  EXPECT_NEAR(s.accuracy, check["accuracy"].get<double>(), 0.005);
  EXPECT_NEAR(s.breakthrough_accuracy, check["breakthrough_accuracy"].get<double>(), 0.005);
}

INSTANTIATE_TEST_SUITE_P(Models, ShippedModel, ::testing::Values("cma-fused.cpm", "cma-craniotomy.cpm", "force-threshold.cpm"),
                         [](const auto& p) {
                           std::string n = std::filesystem::path(p.param).stem().string();
                           for (auto& c : n) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return n;
                         });

}  // namespace
}  // namespace cranio::perception
