// A replay re-runs the model on a recording and must give the states the live run gave —
// also where the live filter was re-armed because the executor refused its lock (ABI 1.2):
// the recording's perception_rearmed events say where, and without them the replay differs.
#include <gtest/gtest.h>

#include <cmath>

#include "perception/cma_pipeline.h"
#include "perception/evaluate.h"
#include "simulation/plate_trial.h"

namespace cranio::perception {
namespace {

TEST(Replay, ReArmsWhereTheLiveFilterWasReArmed) {
  simulation::PlateTrialParams p;
  p.seed = 424243;  // not a training or evaluation seed
  recording::Recording rec = simulation::simulate_plate_trial(p);
  const ModelFile model = read_model(std::string(CRANIO_MODEL_DIR) + "/cma-craniotomy.cpm");
  CmaPipeline live(model, FeatureConfig::from_json(model.meta.at("features")), abf_params(model));
  // The live run as a session records it: each cycle's state with that cycle (lag 0), and one
  // re-arm the cycle after the first lock, as an executor whose gate was still closed asks.
  rec.metadata["state_lag_cycles"] = 0;
  long locked_at = -1;
  bool rearm_next = false;
  for (size_t k = 0; k < rec.cycles.size(); ++k) {
    CycleSamples s;
    s.wrench = rec.wrench[k * 10].data();
    s.wrench_count = 10;
    const size_t a0 = size_t(std::llround(double(k) * 441.0)),
                 a1 = std::min(rec.audio.size(), size_t(std::llround(double(k + 1) * 441.0)));
    s.audio = rec.audio.data() + a0;
    s.audio_count = a1 - a0;
    s.progress = rec.cycles[k].progress;
    const auto& m = rec.cycles[k].tcp_measured;
    s.T_base_tcp =
        Eigen::Translation3d(m[0], m[1], m[2]) * Eigen::Quaterniond(m[3], m[4], m[5], m[6]);
    if (rearm_next) {
      live.rearm();
      rec.events.push_back({rec.cycles[k].time_s, "perception_rearmed", {{"cycle", k}}});
      rearm_next = false;
    }
    rec.cycles[k].state = live.step(s);
    if (locked_at < 0 && live.filter().locked()) {
      locked_at = long(k);
      rearm_next = true;
    }
  }
  ASSERT_GE(locked_at, 0) << "the live run never locked";
  const ReplayResult with = replay_recording(model, rec, "rearmed");
  EXPECT_EQ(with.equal, with.compared);
  EXPECT_EQ(with.recorded_breakthrough_cycle, locked_at);
  // The same recording without its re-arm event: the replay stays locked where the live run
  // was not.
  std::erase_if(rec.events, [](const auto& e) { return e.type == "perception_rearmed"; });
  const ReplayResult without = replay_recording(model, rec, "not rearmed");
  EXPECT_LT(without.equal, without.compared);
}

}  // namespace
}  // namespace cranio::perception
