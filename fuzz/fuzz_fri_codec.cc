// FRI datagrams from the robot controller's UDP port: monitoring and command messages.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fri_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  std::string why;
  if (auto m = cranio::fri::decode_monitoring(bytes, &why)) (void)cranio::fri::encode(*m);
  if (auto c = cranio::fri::decode_command(bytes, &why)) (void)cranio::fri::encode(*c);
  static cranio::fri::FRIMonitoringMessage reused;
  (void)cranio::fri::decode_monitoring_into(bytes, &reused);
  return 0;
}
