// OpenIGTLink messages as 3D Slicer reads them: a pose moves to the RAS world with the tool's
// own frame kept (the tool axis must point where it points), and every message unpacks with a
// valid CRC through the library's own classes.
#include "igtl/igtl_messages.h"

#include <gtest/gtest.h>
#include <igtlMessageHeader.h>
#include <igtlPolyDataMessage.h>
#include <igtlStatusMessage.h>
#include <igtlStringMessage.h>
#include <igtlTransformMessage.h>

#include <Eigen/Geometry>

namespace cranio::server::igtl_messages {
namespace {

// Unpacks `bytes` as message type M, CRC checked.
template <typename M>
typename M::Pointer unpacked(const Bytes& bytes) {
  igtl::MessageHeader::Pointer h = igtl::MessageHeader::New();
  h->InitPack();
  std::memcpy(h->GetPackPointer(), bytes->data(), size_t(h->GetPackSize()));
  h->Unpack();
  typename M::Pointer m = M::New();
  m->SetMessageHeader(h);
  m->AllocatePack();
  EXPECT_EQ(size_t(h->GetPackSize() + m->GetPackBodySize()), bytes->size());
  std::memcpy(m->GetPackBodyPointer(), bytes->data() + h->GetPackSize(),
              size_t(m->GetPackBodySize()));
  EXPECT_TRUE(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY) << "CRC or body";
  return m;
}

TEST(IgtlMessages, APoseGoesToRasWithTheToolFrameKept) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(10, -20, 71.3);
  const Eigen::Isometry3d R = lps_to_ras(T);
  const Eigen::Vector3d flip(-1, -1, 1);
  for (const Eigen::Vector3d& p_tool :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(3, -2, 5)})
    EXPECT_LT((R * p_tool - flip.cwiseProduct(T * p_tool)).norm(), 1e-12) << p_tool.transpose();
  EXPECT_NEAR(R.linear().determinant(), 1.0, 1e-12);

  const auto m = unpacked<igtl::TransformMessage>(transform("ToolTipToModel", T));
  EXPECT_STREQ(m->GetDeviceName(), "ToolTipToModel");
  igtl::Matrix4x4 got;
  m->GetMatrix(got);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(got[r][c], R.matrix()(r, c), 1e-4) << r << "," << c;
}

TEST(IgtlMessages, PolylineStatusAndTextUnpackWithTheirContent) {
  const auto poly = unpacked<igtl::PolyDataMessage>(
      polyline("T_main", {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6)}));
  ASSERT_EQ(poly->GetPoints()->GetNumberOfPoints(), 2);
  float p[3];
  poly->GetPoints()->GetPoint(1, p);
  EXPECT_FLOAT_EQ(p[0], -4);
  EXPECT_FLOAT_EQ(p[1], -5);
  EXPECT_FLOAT_EQ(p[2], 6);
  EXPECT_EQ(poly->GetLines()->GetNumberOfCells(), 1u);

  const auto st = unpacked<igtl::StatusMessage>(
      status("Cranio", status_code("aborted", "emergency stop"), "aborted",
             "emergency stop, and a reason longer than the protocol's twenty bytes"));
  EXPECT_EQ(st->GetCode(), igtl::StatusMessage::STATUS_PANICK_MODE);
  EXPECT_STREQ(st->GetStatusString(), "aborted");
  EXPECT_EQ(std::string(st->GetErrorName()).size(), 19u);
  EXPECT_EQ(status_code("fault", ""), igtl::StatusMessage::STATUS_UNKNOWN_ERROR);
  EXPECT_EQ(status_code("running", ""), igtl::StatusMessage::STATUS_OK);

  const auto tx = unpacked<igtl::StringMessage>(text("CranioEvent", R"({"type":"done"})"));
  EXPECT_STREQ(tx->GetString(), R"({"type":"done"})");
  EXPECT_EQ(tx->GetEncoding(), 106);
}

}  // namespace
}  // namespace cranio::server::igtl_messages
