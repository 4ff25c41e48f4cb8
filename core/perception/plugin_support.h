// What the "cma" and "force-threshold" perception plugins share: reading their configuration
// and model file at create (may throw), and, each control cycle, checking the frame and turning
// it into samples for the feature extractor (no allocation, no lock, no exception).
#pragma once

#include <dlfcn.h>
#include <cranio/plugin.hpp>

#include <cmath>
#include <filesystem>
#include <string_view>

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>

#include "perception/evaluate.h"
#include "perception/features.h"
#include "perception/model_file.h"
#include "robot/abi_pose.h"

namespace cranio::perception {

// Empty when the frame can be used, else why not (a static string: safe on the control path).
inline std::string_view check_frame(const CranioSensorFrame* f, const FeatureConfig& c) {
  if (f == nullptr) return "sensor frame is null";
  if (f->struct_size < sizeof(CranioSensorFrame)) return "sensor frame struct_size is too small";
  if (f->wrench_count > 0 && f->wrench == nullptr) return "wrench_count > 0 but wrench is null";
  if (f->audio_count > 0 && f->audio == nullptr) return "audio_count > 0 but audio is null";
  if (f->wrench_rate_hz != c.force_rate_hz)
    return "wrench_rate_hz differs from the model's force_rate_hz";
  if (f->audio_rate_hz != c.audio_rate_hz)
    return "audio_rate_hz differs from the model's audio_rate_hz";
  if (f->wrench_count > 1000 || f->audio_count > 100000)
    return "more samples in one cycle than a 10 ms cycle can hold";
  for (uint64_t i = 0; i < 6 * f->wrench_count; ++i)
    if (!std::isfinite(f->wrench[i])) return "wrench sample is not finite";
  if (!std::isfinite(f->progress)) return "progress is not finite";
  return {};
}

// The checks both plugins make first each cycle: OK, or the error already written to `error`.
inline CranioStatus check_step(const CranioSensorFrame* f, const CranioPerceptionOutput* out,
                               const FeatureConfig& c, CranioError* error) {
  if (out == nullptr || out->struct_size < sizeof(CranioPerceptionOutput)) {
    cranio::plugin::set_error(error, "perception output is null or too small");
    return CRANIO_ERROR_INVALID_ARGUMENT;
  }
  if (const auto why = check_frame(f, c); !why.empty()) {
    cranio::plugin::set_error(error, why);
    return CRANIO_ERROR_INVALID_ARGUMENT;
  }
  return CRANIO_OK;
}

inline CycleSamples to_samples(const CranioSensorFrame& f) {
  CycleSamples s;
  s.wrench = f.wrench;
  s.wrench_count = f.wrench_count;
  s.audio = f.audio;
  s.audio_count = f.audio_count;
  s.progress = f.progress;
  s.T_base_tcp = robot::from_abi(f.T_base_tcp);
  return s;
}

// The configuration JSON (empty: {}), refusing keys other than `keys`.
inline nlohmann::json parse_plugin_config(std::string_view config,
                                          std::initializer_list<const char*> keys,
                                          const std::string& plugin) {
  nlohmann::json c = nlohmann::json::object();
  if (!config.empty()) {
    c = nlohmann::json::parse(config, nullptr, false);
    if (c.is_discarded() || !c.is_object())
      throw std::invalid_argument(plugin + " configuration must be a JSON object");
  }
  for (const auto& [key, value] : c.items()) {
    bool known = false;
    for (const char* k : keys) known |= key == k;
    if (!known) throw std::invalid_argument(plugin + ": unknown configuration key '" + key + "'");
  }
  return c;
}

// The shipped model `file_name`: share/cranio/models of the prefix this plugin is installed in
// (lib/cranio/plugins/x.so → ../../../share/cranio/models), else `build_path` (the source tree's
// models/, for a plugin in the build tree).
inline std::string shipped_model_path(const std::string& file_name, const std::string& build_path) {
  Dl_info self{};
  if (dladdr(reinterpret_cast<void*>(&shipped_model_path), &self) && self.dli_fname) {
    const auto installed = std::filesystem::path(self.dli_fname).parent_path() / ".." / ".." /
                           ".." / "share" / "cranio" / "models" / file_name;
    std::error_code ec;
    if (std::filesystem::exists(installed, ec)) return installed.lexically_normal().string();
  }
  return build_path;
}

// Reads a model of `kind` and checks it was made for what the sensors deliver.
inline ModelFile load_model_for(const std::string& path, const std::string& kind,
                                const FeatureConfig& sensors) {
  ModelFile model;
  try {
    model = read_model(path);
    if (model_kind(model) != kind)
      throw std::invalid_argument(path + " is a '" + model_kind(model) + "' model, not '" + kind +
                                  "'");
    const std::string why = sensors.mismatch(FeatureConfig::from_json(model.meta.at("features")));
    if (!why.empty()) throw std::invalid_argument(path + " does not fit the sensors: " + why);
  } catch (const ModelFileError& e) {
    throw std::invalid_argument(e.what());
  }
  return model;
}

}  // namespace cranio::perception
