#include "igtl/igtl_messages.h"

#include <igtlPolyDataMessage.h>
#include <igtlStatusMessage.h>
#include <igtlStringMessage.h>
#include <igtlTimeStamp.h>
#include <igtlTransformMessage.h>

namespace cranio::server::igtl_messages {
namespace {

const Eigen::Matrix3d& flip() {
  static const Eigen::Matrix3d F = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  return F;
}

Bytes packed(igtl::MessageBase& m) {
  m.Pack();
  const auto* p = static_cast<const uint8_t*>(m.GetPackPointer());
  return std::make_shared<const std::vector<uint8_t>>(p, p + m.GetPackSize());
}

void stamp_now(igtl::MessageBase& m) {
  igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
  ts->GetTime();
  m.SetTimeStamp(ts);
}

}  // namespace

Eigen::Isometry3d lps_to_ras(const Eigen::Isometry3d& T_world_lps_tool) {
  // Only the world changes, not the tool's own frame: a tool point p lands at F (R p + t).
  // F is a rotation (two axes flipped), so F R stays one.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = flip() * T_world_lps_tool.linear();
  T.translation() = flip() * T_world_lps_tool.translation();
  return T;
}

Bytes transform(const std::string& device, const Eigen::Isometry3d& T_lps) {
  const Eigen::Matrix4d M = lps_to_ras(T_lps).matrix();
  igtl::Matrix4x4 m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[r][c] = static_cast<float>(M(r, c));
  igtl::TransformMessage::Pointer msg = igtl::TransformMessage::New();
  msg->SetDeviceName(device.c_str());
  msg->SetMatrix(m);
  stamp_now(*msg);
  return packed(*msg);
}

Bytes polyline(const std::string& device, const std::vector<Eigen::Vector3d>& points_lps) {
  igtl::PolyDataPointArray::Pointer points = igtl::PolyDataPointArray::New();
  std::vector<igtlUint32> ids;
  ids.reserve(points_lps.size());
  for (const auto& p : points_lps) {
    const Eigen::Vector3d q = flip() * p;
    points->AddPoint(static_cast<igtlFloat32>(q.x()), static_cast<igtlFloat32>(q.y()),
                     static_cast<igtlFloat32>(q.z()));
    ids.push_back(static_cast<igtlUint32>(ids.size()));
  }
  igtl::PolyDataCellArray::Pointer lines = igtl::PolyDataCellArray::New();
  if (ids.size() >= 2) lines->AddCell(static_cast<int>(ids.size()), ids.data());
  igtl::PolyDataMessage::Pointer msg = igtl::PolyDataMessage::New();
  msg->SetDeviceName(device.c_str());
  msg->SetPoints(points);
  msg->SetLines(lines);
  stamp_now(*msg);
  return packed(*msg);
}

Bytes status(const std::string& device, int code, const std::string& state,
             const std::string& reason) {
  igtl::StatusMessage::Pointer msg = igtl::StatusMessage::New();
  msg->SetDeviceName(device.c_str());
  msg->SetCode(code);
  msg->SetSubCode(0);
  msg->SetErrorName(reason.substr(0, 19).c_str());
  msg->SetStatusString(state.c_str());
  stamp_now(*msg);
  return packed(*msg);
}

Bytes text(const std::string& device, const std::string& utf8) {
  igtl::StringMessage::Pointer msg = igtl::StringMessage::New();
  msg->SetDeviceName(device.c_str());
  msg->SetEncoding(106);
  msg->SetString(utf8.c_str());
  stamp_now(*msg);
  return packed(*msg);
}

int status_code(const std::string& state, const std::string& reason) {
  if (state == "fault") return igtl::StatusMessage::STATUS_UNKNOWN_ERROR;
  if (state == "aborted" && reason == "emergency stop")
    return igtl::StatusMessage::STATUS_PANICK_MODE;
  return igtl::StatusMessage::STATUS_OK;
}

}  // namespace cranio::server::igtl_messages
