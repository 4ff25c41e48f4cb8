// What a perception plugin does each control cycle, shared by the "cma" and "force-threshold"
// plugins: check the frame against the feature configuration, turn it into a feature frame,
// and copy the result out. No allocation, no lock, no exception on the normal path.
#pragma once

#include <cranio/plugin.h>

#include <cmath>
#include <string_view>

#include "perception/features.h"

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

inline CycleSamples to_samples(const CranioSensorFrame& f) {
  CycleSamples s;
  s.wrench = f.wrench;
  s.wrench_count = f.wrench_count;
  s.audio = f.audio;
  s.audio_count = f.audio_count;
  s.progress = f.progress;
  const auto& p = f.T_base_tcp;
  s.T_base_tcp.translation() =
      Eigen::Vector3d(p.position_mm[0], p.position_mm[1], p.position_mm[2]);
  s.T_base_tcp.linear() = Eigen::Quaterniond(p.quaternion_wxyz[0], p.quaternion_wxyz[1],
                                             p.quaternion_wxyz[2], p.quaternion_wxyz[3])
                              .normalized()
                              .toRotationMatrix();
  return s;
}

}  // namespace cranio::perception
