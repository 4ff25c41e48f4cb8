#include "fri_codec.h"

namespace cranio::fri {
namespace {

template <typename M>
std::optional<M> decode(std::string_view bytes, uint32_t id, const char* what, std::string* why) {
  if (bytes.size() > kMaxDatagramBytes) {
    *why = std::string(what) + ": " + std::to_string(bytes.size()) + " bytes > 1500";
    return std::nullopt;
  }
  M m;
  if (!m.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    *why = std::string(what) + ": not a valid protobuf message (or a required field is missing)";
    return std::nullopt;
  }
  if (m.header().messageidentifier() != id) {
    *why = std::string(what) + ": message identifier " + std::to_string(m.header().messageidentifier()) +
           " is not " + std::to_string(id);
    return std::nullopt;
  }
  return m;
}

}  // namespace

std::optional<FRIMonitoringMessage> decode_monitoring(std::string_view bytes, std::string* why) {
  return decode<FRIMonitoringMessage>(bytes, kMonitoringMessageId, "monitoring message", why);
}

std::optional<FRICommandMessage> decode_command(std::string_view bytes, std::string* why) {
  return decode<FRICommandMessage>(bytes, kCommandMessageId, "command message", why);
}

std::string encode(const FRICommandMessage& m) { return m.SerializeAsString(); }
std::string encode(const FRIMonitoringMessage& m) { return m.SerializeAsString(); }

}  // namespace cranio::fri
