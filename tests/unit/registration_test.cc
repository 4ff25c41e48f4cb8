// Registration on real Kinect data (PCL's person.pcd and its face templates, metres) and on
// simulated depth-camera views of the phantom with a known truth; landmarks as the coarse
// stage; hand-eye calibration against a synthetic truth; bad clouds refused by name.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "phantom/phantom_skull.h"
#include "registration/hand_eye.h"
#include "registration/simulated_view.h"
#include "registration/surface_registration.h"

namespace cranio::registration {
namespace {

const std::string kClouds = std::string(CRANIO_SHARED_DATA) + "/pointclouds/";

Eigen::Isometry3d pose(const Eigen::Vector3d& axis, double deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}
double angle_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / M_PI;
}

TEST(Registration, AKinectFaceTemplateIsFoundInThePersonCloudFromAnyStartingPose) {
  const Cloud person = read_cloud_file(kClouds + "person.pcd", CloudUnit::kMetre);
  EXPECT_EQ(person.size(), 242749u);  // the finite points of the organised 640×480 cloud
  const Cloud tmpl = read_cloud_file(kClouds + "face_template_0.pcd", CloudUnit::kMetre);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : tmpl) c += p;
  c /= double(tmpl.size());
  RegistrationOptions o;
  o.coarse_voxel_mm = 5;
  o.fine_voxel_mm = 2;
  o.normal_radius_mm = 12;
  o.feature_radius_mm = 30;
  o.inlier_mm = 4;
  // The templates come from other views (no pose is known): the answer must not depend on
  // where the template starts. Register it as it is, and moved 40 mm and 20° about its centre.
  const auto r0 = register_surface(tmpl, person, o);
  const Eigen::Isometry3d M = Eigen::Translation3d(c + Eigen::Vector3d(40, -10, 25)) *
                              pose({0.3, 1, 0.2}, 20, Eigen::Vector3d::Zero()) *
                              Eigen::Translation3d(-c);
  Cloud moved;
  for (const auto& p : tmpl) moved.push_back(M * p);
  const auto r1 = register_surface(moved, person, o);
  const Eigen::Isometry3d a = r0.T_target_source, b = r1.T_target_source * M;
  std::printf(
      "face template 0: %zu pts, fitness %.3f / %.3f, rmse %.2f / %.2f mm, the two "
      "answers differ by %.2f mm, %.2f°; TRE est %.2f mm; %.0f + %.0f ms\n",
      tmpl.size(), r0.fitness, r1.fitness, r0.rmse_mm, r1.rmse_mm, (a * c - b * c).norm(),
      angle_deg(a, b), r0.tre_mm, r0.coarse_ms, r0.fine_ms);
  for (const auto* r : {&r0, &r1}) {
    EXPECT_GT(r->fitness, 0.8);
    EXPECT_LT(r->rmse_mm, 2.5);  // the Kinect's noise at 0.7 m is ~1.5 mm
  }
  EXPECT_LT((a * c - b * c).norm(), 5.0);
  EXPECT_LT(angle_deg(a, b), 3.0);
}

class PhantomView : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    skull_ = std::make_unique<phantom::PhantomSkull>(phantom::PhantomParams{});
    center_ = skull_->outer_point_mm(Eigen::Vector3d(0.2, 0.1, 1).normalized());
    model_ = std::make_unique<Cloud>(sample_surface(skull_->mesh(), 1.0, 3));
  }
  static inline std::unique_ptr<phantom::PhantomSkull> skull_;
  static inline std::unique_ptr<Cloud> model_;
  static inline Eigen::Vector3d center_;
};

TEST_F(PhantomView, ASimulatedDepthViewRegistersWithinTwoMillimetresAtTheWindow) {
  // A camera 600 mm away, 25° off the window axis.
  const Eigen::Vector3d view = Eigen::Vector3d(0.5, -0.2, 1).normalized();
  const Eigen::Isometry3d T_camera_model = look_at(center_, view, 600);
  const Cloud cloud = simulate_depth_view(skull_->mesh(), T_camera_model, DepthCamera{}, 7);
  ASSERT_GT(cloud.size(), 8000u);
  RegistrationOptions o;
  o.tre_point_mm = center_;
  const Eigen::Isometry3d truth = T_camera_model.inverse();  // T_model_camera
  // The phantom is nearly a dome: features alone can confuse it with itself turned about its
  // vertex, so the cell layout's rough guess (10 mm, 8° off) starts the fine stage.
  o.initial = pose({1, -1, 0.5}, 8, {6, -5, 6}) * truth;
  const auto r = register_surface(cloud, *model_, o);
  const double err_mm = (r.T_target_source * (T_camera_model * center_) - center_).norm();
  std::printf(
      "phantom view: %zu pts, fitness %.3f, rmse %.2f mm, error at window %.3f mm, "
      "%.3f°, TRE est %.3f mm (cov %.3f, spread %.3f), coarse %.0f ms fine %.0f ms\n",
      cloud.size(), r.fitness, r.rmse_mm, err_mm, angle_deg(r.T_target_source, truth), r.tre_mm,
      r.tre_covariance_mm, r.tre_spread_mm, r.coarse_ms, r.fine_ms);
  EXPECT_EQ(r.coarse_method, "initial");
  EXPECT_TRUE(r.converged);
  EXPECT_GT(r.fitness, 0.9);
  EXPECT_LT(r.rmse_mm, 1.5);
  // A smooth dome leaves the rotation about its centre weakly held: with Kinect-v1 depth noise
  // (~1 mm at 0.6 m) the error at the window is about a millimetre (0.01 mm without noise).
  EXPECT_LT(err_mm, 2.0);
  EXPECT_LT(angle_deg(r.T_target_source, truth), 2.0);
  // The estimate is of the right size.
  EXPECT_GT(r.tre_mm, err_mm / 3);
  EXPECT_LT(r.tre_mm, err_mm * 3 + 0.2);
}

TEST_F(PhantomView, LandmarkPairsGiveTheCoarseStageAndTheSameAnswer) {
  const Eigen::Isometry3d T_camera_model = look_at(center_, Eigen::Vector3d::UnitZ(), 650);
  const Cloud cloud = simulate_depth_view(skull_->mesh(), T_camera_model, DepthCamera{}, 8);
  RegistrationOptions o;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0, 2.0);  // picked by hand: a couple of millimetres off
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(0.3, 0, 1), Eigen::Vector3d(-0.2, 0.3, 1),
                                     Eigen::Vector3d(0, -0.3, 1), Eigen::Vector3d(0.1, 0.1, 1)}) {
    const Eigen::Vector3d m = skull_->outer_point_mm(dir.normalized());
    o.landmarks.push_back({T_camera_model * m + Eigen::Vector3d(g(rng), g(rng), g(rng)), m});
  }
  o.tre_point_mm = center_;
  const auto r = register_surface(cloud, *model_, o);
  std::printf("landmarks: fine %.0f ms of %.0f ms, %zu/%zu fine points\n", r.fine_ms, r.total_ms,
              r.fine_source_points, r.fine_target_points);
  EXPECT_EQ(r.coarse_method, "landmarks");
  EXPECT_GT(r.landmark_rmse_mm, 0.5);
  const double err_mm = (r.T_target_source * (T_camera_model * center_) - center_).norm();
  EXPECT_LT(err_mm, 2.0);
  o.landmarks.resize(2);
  try {
    register_surface(cloud, *model_, o);
    FAIL() << "two landmarks accepted";
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.details().value("field", ""), "landmarks");
  }
}

TEST(Registration, BadCloudsAreRefusedByName) {
  try {
    read_cloud("this is not a cloud", CloudUnit::kMetre, std::filesystem::temp_directory_path());
    FAIL();
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.code(), "bad_cloud");
  }
  std::ifstream in(kClouds + "face_template_1.pcd", std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  const std::string cut = bytes.str().substr(0, 300);  // a header and a few points
  EXPECT_THROW(read_cloud(cut, CloudUnit::kMetre, std::filesystem::temp_directory_path()),
               RegistrationError);
  EXPECT_THROW(parse_unit("cm"), RegistrationError);
  const Cloud ok =
      read_cloud(bytes.str(), CloudUnit::kMillimetre, std::filesystem::temp_directory_path());
  const Cloud in_m = read_cloud_file(kClouds + "face_template_1.pcd", CloudUnit::kMetre);
  ASSERT_EQ(ok.size(), in_m.size());
  EXPECT_NEAR(in_m[0].z(), 1000 * ok[0].z(), 1e-3);
  // A point a million kilometres off (found by review: the voxel grids' integer cell keys and
  // the closest-point grid's indices would overflow on it) is refused, naming it.
  const std::string far =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
      "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0 0.6\n1e9 0 0.6\n";
  try {
    read_cloud(far, CloudUnit::kMetre, std::filesystem::temp_directory_path());
    FAIL() << "a point 1e9 m away was read";
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.code(), "bad_cloud");
    EXPECT_NE(std::string(e.what()).find("point 1 "), std::string::npos) << e.what();
  }
}

TEST(Registration, APlyWhoseHeaderAndDataDisagreeIsRefusedNotReadPastItsBuffer) {
  // Found by fuzz_point_cloud: a property listed twice and no vertex element made PCL's
  // fromPCLPointCloud2 bind a reference into an empty vector (UBSan), reading past it.
  static const char kCrash[] =
      "ply\x0a"
      "format ascii 1.0\x0a"
      "e 2\x0a"
      "propererty fl\x87"
      "at y\x0a"
      "propty float y\x0a"
      "pro1erty float z\x0a"
      "+nd_header\x0a"
      " \xed"
      "\xff"
      "\xff"
      "\xff"
      "ob00 0\x0a"
      "1 1 1\x0a";
  try {
    read_cloud(std::string(kCrash, sizeof kCrash - 1), CloudUnit::kMillimetre,
               std::filesystem::temp_directory_path());
    FAIL();
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.code(), "bad_cloud") << e.what();
    // Refused by the PLY grammar before PCL parses it (it once got as far as the converted
    // cloud's check), not later for having too few points.
    const std::string what = e.what();
    EXPECT_NE(what.find("the PLY header"), std::string::npos) << what;
  }
}

TEST(Registration, APcdHeaderOutsideTheGrammarNeverReachesPcl) {
  // "FIELDSDATA" segfaulted PCL 1.13's PCDReader (fuzz_point_cloud, minimised).
  for (const std::string bad :
       {"FIELDSDATA", "FIELDS x y z\nDATA ascii\n",
        "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0\n",
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0\n"}) {
    try {
      read_cloud(bad, CloudUnit::kMillimetre, std::filesystem::temp_directory_path());
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const RegistrationError& e) {
      EXPECT_NE(std::string(e.what()).find("PCD header is malformed"), std::string::npos)
          << e.what();
    }
  }
}

TEST(Registration, AnAsciiPcdBodyThatDisagreesWithItsHeaderNeverReachesPcl) {
  // fuzz_point_cloud: PCL 1.13's readBodyASCII segfaulted on a face template whose body had
  // more lines than POINTS, a word for a number and lines run together.
  const std::string head =
      "# .PCD v.7\nVERSION .7\nFIELDS x y z _\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 4\n"
      "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n";
  const std::string line = "-0.08 0.04 0.71 0 0 128 63\n";
  auto refusal = [&](const std::string& body) {
    try {
      read_cloud(head + body, CloudUnit::kMetre, std::filesystem::temp_directory_path());
    } catch (const RegistrationError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refusal(line + line + line).find("more than the 2 points"), std::string::npos);
  EXPECT_NE(refusal(line).find("holds 1 points; the header declares 2"), std::string::npos);
  EXPECT_NE(refusal("COLUMNS4276 0.04 0.71 0 0 128 63\n" + line).find("'COLUMNS4276' is not"),
            std::string::npos);
  EXPECT_NE(refusal("-0.08 0.04 0.71 0 0 1\xf5\xff 63\n" + line).find("is not a number"),
            std::string::npos);
  EXPECT_NE(refusal("-0.08 0.04 0.71 0 0 128\n" + line).find("does not have the 7 values"),
            std::string::npos);
  EXPECT_NE(refusal(line + "-0.08 0.04 0.71 0 0 128 63 1\n").find("does not have the 7"),
            std::string::npos);
  EXPECT_NE(refusal("-0.08 0.04 0.71 0 0 1.5 63\n" + line).find("is not a number"),
            std::string::npos)
      << "an integer field holds a fraction";
  // Blank lines and CRLF are PCD (PCL skips empty lines); then only the point count counts.
  EXPECT_NE(refusal(line + "\r\n\n" + line).find("finite points"), std::string::npos);
}

TEST(Registration, APcdHeaderCannotSizeTablesOrOverflowItsCounts) {
  auto refusal = [](const std::string& pcd) {
    try {
      read_cloud(pcd, CloudUnit::kMetre, std::filesystem::temp_directory_path());
    } catch (const RegistrationError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  // 20 fields of COUNT 999999 in the 512 bytes sniffed: a 20 M-entry table before (review of
  // 6f28f71; the grammar's 64 KiB would have allowed 5000 such fields had the sniff not).
  std::string fields = "FIELDS", sizes = "SIZE", types = "TYPE", counts = "COUNT";
  for (int f = 0; f < 20; ++f)
    fields += " f" + std::to_string(f), sizes += " 1", types += " F", counts += " 999999";
  const std::string many = fields + "\n" + sizes + "\n" + types + "\n" + counts +
                           "\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0\n";
  EXPECT_NE(refusal(many).find("values; at most 4096"), std::string::npos) << refusal(many);
  // WIDTH × HEIGHT wrapping round to POINTS.
  const std::string wrap =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4294967296\nHEIGHT 4294967296\nPOINTS "
      "0\nDATA ascii\n";
  EXPECT_NE(refusal(wrap).find("WIDTH × HEIGHT is not POINTS"), std::string::npos) << refusal(wrap);
  // An unsigned 8-byte value above a long long's range is a number (PCL writes them).
  std::string big =
      "FIELDS x y z id\nSIZE 4 4 4 8\nTYPE F F F U\nWIDTH 120\nHEIGHT 1\nPOINTS 120\nDATA "
      "ascii\n";
  for (int i = 0; i < 120; ++i)
    big += "0." + std::to_string(100 + i) + " 1 2 18446744073709551615\n";  // within 100 m
  EXPECT_EQ(refusal(big), "accepted");
}

TEST(Registration, AnEmptyCloudIsRefusedBeforeConversion) {
  // fuzz_point_cloud: PCL's fromPCLPointCloud2 indexes an empty cloud (UBSan).
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n";
  try {
    read_cloud(ply, CloudUnit::kMillimetre, std::filesystem::temp_directory_path());
    FAIL();
  } catch (const RegistrationError& e) {
    EXPECT_NE(std::string(e.what()).find("holds no points"), std::string::npos) << e.what();
  }
}

TEST(Registration, ACloudHeaderDeclaringABillionPointsIsRefusedBeforePclAllocates) {
  const std::string pcd =
      "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000000000\n"
      "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1000000000\nDATA binary\n" +
      std::string(1000, '\0');
  try {
    read_cloud(pcd, CloudUnit::kMillimetre, std::filesystem::temp_directory_path());
    FAIL();
  } catch (const RegistrationError& e) {
    EXPECT_NE(std::string(e.what()).find("declares 1000000000 points"), std::string::npos)
        << e.what();
  }
}

TEST(HandEye, ParkRecoversTheCameraAndTsaiAgreesForBothMountings) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  const Eigen::Isometry3d X = pose({0.2, -0.4, 1}, 95, {40, -25, 80});  // the unknown
  const Eigen::Isometry3d T_base_target = pose({1, 0, 0}, 180, {600, 50, 20});
  for (const bool eye_in_hand : {true, false}) {
    std::vector<HandEyePair> pairs;
    for (int i = 0; i < 12; ++i) {
      const Eigen::Isometry3d F = pose({g(rng), g(rng), g(rng)}, 20 + 10 * std::abs(g(rng)),
                                       {500 + 60 * g(rng), 60 * g(rng), 400 + 60 * g(rng)});
      // Eye-in-hand: camera on the flange sees a target fixed in the base.
      // Eye-to-hand: a fixed camera (X = T_base_camera) sees a target on the flange.
      Eigen::Isometry3d T_camera_target =
          eye_in_hand ? (F * X).inverse() * T_base_target : X.inverse() * F * T_base_target;
      T_camera_target = pose({g(rng), g(rng), g(rng)}, 0.02 * std::abs(g(rng)),
                             0.05 * Eigen::Vector3d(g(rng), g(rng), g(rng))) *
                        T_camera_target;  // detection noise
      pairs.push_back({F, T_camera_target});
    }
    const auto r = calibrate_hand_eye(pairs, eye_in_hand);
    EXPECT_LT(angle_deg(r.T, X), 0.1) << eye_in_hand;
    EXPECT_LT((r.T.translation() - X.translation()).norm(), 0.5) << eye_in_hand;
    EXPECT_TRUE(r.agree) << r.disagreement_deg << "° " << r.disagreement_mm << " mm";
    EXPECT_LT(r.residual_translation_mm, 1.0);
  }
  EXPECT_THROW(calibrate_hand_eye({}, true), RegistrationError);
  std::vector<HandEyePair> some(4, {Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()});
  EXPECT_THROW(calibrate_hand_eye(some, true, "guess"), RegistrationError);
}

}  // namespace
}  // namespace cranio::registration
