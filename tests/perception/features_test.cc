// The streaming preprocessing: frame layout, the spectrum puts a tone in its band, force
// statistics and the depth prior, the model file round trip and its refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "perception/features.h"
#include "perception/model_file.h"

namespace cranio::perception {
namespace {

TEST(Features, AToneLandsInItsBandAndForceStatisticsAreRight) {
  FeatureConfig c;
  StreamingFeatures s(c);
  std::vector<float> frame(static_cast<size_t>(c.frame_dim()));
  std::vector<float> audio(441);
  std::vector<double> wrench(60, 0.0);
  for (int k = 0; k < 10; ++k)
    wrench[static_cast<size_t>(6 * k + 1)] = -(k % 2 ? 6.0 : 4.0);  // |F| 4, 6, 4, …
  CycleSamples cs;
  cs.wrench = wrench.data();
  cs.wrench_count = 10;
  cs.audio = audio.data();
  cs.audio_count = audio.size();
  cs.progress = 0.25;
  uint64_t n = 0;
  for (int cycle = 0; cycle < 4; ++cycle) {
    for (auto& a : audio)
      a = static_cast<float>(0.5 * std::sin(2 * M_PI * 3000.0 * double(n++) / 44100.0));
    cs.T_base_tcp.translation() = Eigen::Vector3d(0, 0, -0.5 * cycle);
    cs.T_base_tcp.linear() =
        Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    s.push(cs, frame.data());
  }
  EXPECT_NEAR(frame[1], -5.0, 1e-6);  // mean Fy
  EXPECT_NEAR(frame[6], 5.0, 1e-6);   // mean |F|
  EXPECT_NEAR(frame[7], 1.0, 1e-6);   // its spread within the cycle
  EXPECT_NEAR(frame[8], 0.0, 1e-6);   // no change since the last cycle
  const float* sound = frame.data() + c.force_dim();
  int loudest = 0;
  for (int b = 1; b < c.sound_bands; ++b)
    if (sound[b] > sound[loudest]) loudest = b;
  const double lo =
      c.band_low_hz * std::pow(c.band_high_hz / c.band_low_hz, double(loudest) / c.sound_bands);
  const double hi =
      c.band_low_hz * std::pow(c.band_high_hz / c.band_low_hz, double(loudest + 1) / c.sound_bands);
  EXPECT_LE(lo, 3000 * 1.05);
  EXPECT_GE(hi, 3000 / 1.05);
  EXPECT_NEAR(sound[c.sound_bands], std::log10(0.5 / std::sqrt(2.0)), 0.01);  // log RMS
  const float* prior = sound + c.sound_dim();
  EXPECT_FLOAT_EQ(prior[0], 0.25f);
  EXPECT_NEAR(prior[1], 1.5 / c.depth_scale_mm, 1e-6);  // 1.5 mm along the tool (−z)
  // 0.5 mm a cycle is 50 mm/s; the EMA (0.3) from 0 after three moves: 15, 25.5, 32.85.
  EXPECT_NEAR(prior[2], 32.85, 1e-3);
  EXPECT_EQ(feature_names(c).size(), static_cast<size_t>(c.frame_dim()));
}

TEST(Features, ConfigurationMismatchNamesTheField) {
  FeatureConfig a, b;
  b.fft_size = 2048;
  EXPECT_NE(a.mismatch(b).find("fft_size"), std::string::npos);
  EXPECT_TRUE(a.mismatch(FeatureConfig::from_json(a.to_json())).empty());
  EXPECT_THROW(FeatureConfig::from_json({{"sound_bands", 0}}), std::invalid_argument);
  EXPECT_THROW(FeatureConfig::from_json({{"band_high_hz", 30000}}), std::invalid_argument);
}

TEST(ModelFile, RoundTripsAndRefusesDamage) {
  ModelFile m;
  m.meta = {{"kind", "cma"}, {"note", "test"}};
  m.tensors["a.weight"] = {{2, 3}, {1, 2, 3, 4, 5, 6}};
  m.tensors["b"] = {{1}, {7}};
  const auto path = std::filesystem::temp_directory_path() / "cranio-model-test.cpm";
  write_model(path, m);
  const ModelFile r = read_model(path);
  EXPECT_EQ(r.tensors.at("a.weight").data, m.tensors.at("a.weight").data);
  EXPECT_EQ(r.meta["note"], "test");
  EXPECT_THROW(r.get("a.weight", {3, 2}), ModelFileError);
  EXPECT_THROW(r.get("c", {1}), ModelFileError);
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 2);
  EXPECT_THROW(read_model(path), ModelFileError);
  std::ofstream(path) << "CRANIORC not a model";
  EXPECT_THROW(read_model(path), ModelFileError);
  std::filesystem::remove(path);
  EXPECT_THROW(read_model(path), ModelFileError);
}

}  // namespace
}  // namespace cranio::perception
