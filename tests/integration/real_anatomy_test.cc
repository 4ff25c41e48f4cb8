// The simulator mills what was planned, through REST alone: an anatomical phantom's CT (made
// by cranio-phantom), VTK's real head CT headsq.mha, and the phantom's two-surface mesh are
// uploaded, planned on, and milled in a session on the sim hardware with no warning; the truth
// names the model it was computed on.
#include <zip.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "../unit/dicom_writer.h"
#include "../unit/test_dir.h"
#include "craniod_process.h"
#include "geometry/ct_import.h"
#include "http_client.h"

namespace cranio::testing {
namespace {

using Clock = std::chrono::steady_clock;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class RealAnatomy : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    // The anatomical phantom of seed 3: its CT, its two-surface mesh, and its window sites.
    const auto info = dir_->path() / "phantom.json";
    const std::string cmd = std::string(CRANIO_PHANTOM_PATH) + " --anatomical --seed 3 --ct " +
                            (dir_->path() / "a3.mha").string() + " --mesh " +
                            (dir_->path() / "a3.stl").string() + " --voxel-mm 0.8 --windows 4 > " +
                            info.string();
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    phantom_ = json::parse(slurp(info));
    std::vector<std::string> args = {"--plugin-dir", CRANIO_PLUGIN_DIR, "--max-body-bytes",
                                     "67108864"};
    server_ = std::make_unique<Craniod>(dir_->path() / "data", args);
    admin_ = server_->admin_token();
  }
  static void TearDownTestSuite() {
    server_.reset();
    dir_.reset();
  }
  static uint16_t port() { return server_->port(); }

  static json upload(const std::string& bytes, const std::string& query) {
    auto r = request(port(), http::verb::post, "/api/v1/models?" + query, admin_, bytes,
                     "application/octet-stream");
    EXPECT_TRUE(r.status == 201 || r.status == 200) << r.body.substr(0, 500);
    return r.body_json();
  }
  static json plan(const json& body) {
    auto r = request(port(), http::verb::post, "/api/v1/plans", admin_, body.dump());
    EXPECT_EQ(r.status, 201) << r.body.substr(0, 800);
    return r.body_json();
  }
  // A whole session on the sim, as fast as it goes; the ended session.
  static json mill(int64_t plan_id) {
    auto c = request(port(), http::verb::post, "/api/v1/sessions", admin_,
                     json{{"plan_id", plan_id}, {"realtime", false}}.dump());
    EXPECT_EQ(c.status, 201) << c.body.substr(0, 800);
    const json created = c.body_json();
    EXPECT_EQ(created.value("warnings", json::array()).size(), 1u)
        << "only the no-registration warning: " << created.dump();
    const int64_t id = created.value("id", int64_t{0});
    request(port(), http::verb::post, "/api/v1/sessions/" + std::to_string(id) + "/start", admin_);
    const auto until = Clock::now() + std::chrono::minutes(3);
    json s;
    while (Clock::now() < until) {
      s = request(port(), http::verb::get, "/api/v1/sessions/" + std::to_string(id), admin_)
              .body_json();
      const std::string st = s.value("state", "");
      if (st == "fault")  // free the robot for the next test; the caller sees the fault
        request(port(), http::verb::post, "/api/v1/sessions/" + std::to_string(id) + "/acknowledge",
                admin_);
      if (st == "done" || st == "aborted" || st == "fault") return s;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "session did not end: " << s.dump();
    return s;
  }
  static json first_window() { return phantom_["windows"][0]; }

  static inline std::unique_ptr<TempDir> dir_;
  static inline std::unique_ptr<Craniod> server_;
  static inline std::string admin_;
  static inline json phantom_;
};

TEST_F(RealAnatomy, ASessionOnAnAnatomicalPhantomsCtMillsThatCt) {
  const json model = upload(slurp(dir_->path() / "a3.mha"), "name=anatomical-3.mha");
  ASSERT_EQ(model["kind"], "ct");
  const json w = first_window();
  const json p = plan({{"model_id", model["id"]},
                       {"center_mm", w["center_mm"]},
                       {"use_outer_normal", true},
                       {"radius_mm", 6},
                       {"depth_per_turn_mm", 1.0}});
  ASSERT_TRUE(p.contains("id"));
  const json s = mill(p["id"]);
  EXPECT_EQ(s["state"], "done") << s["reason"];
  const json& truth = s["truth"];
  ASSERT_TRUE(truth.is_object()) << s.dump().substr(0, 800);
  EXPECT_EQ(truth["truth_source"]["kind"], "ct");
  EXPECT_EQ(truth["truth_source"]["model_id"], model["id"]);
  EXPECT_GT(truth["removed_mm3"].get<double>(), 100.0) << "the cut went into the CT's bone";
}

TEST_F(RealAnatomy, ASessionOnHeadsqMillsTheRealScanAtItsOwnThreshold) {
  const json model = upload(slurp(std::string(CRANIO_SHARED_DATA) + "/ct/headsq.mha"),
                            "name=headsq.mha&iso_hu=1150");
  // The upper frontal surface, where the planner plans on headsq (tests/unit/model_import_test).
  const json p = plan({{"model_id", model["id"]},
                       {"center_mm", {128.548, 20.6398, 16.0}},
                       {"use_outer_normal", true},
                       {"radius_mm", 4},
                       {"depth_per_turn_mm", 1.5}});
  ASSERT_TRUE(p.contains("id"));
  const json s = mill(p["id"]);
  const json& truth = s["truth"];
  ASSERT_TRUE(truth.is_object()) << s.dump().substr(0, 800);
  EXPECT_EQ(truth["truth_source"]["kind"], "ct");
  EXPECT_EQ(truth["truth_source"]["bone_threshold"], 1150.0);
  EXPECT_GT(truth["removed_mm3"].get<double>(), 10.0);
}

TEST_F(RealAnatomy, ASessionOnATwoSurfaceMeshMillsThatMesh) {
  const json model = upload(slurp(dir_->path() / "a3.stl"), "name=anatomical-3.stl&unit=mm");
  ASSERT_EQ(model["kind"], "mesh");
  const json w = first_window();
  const json p = plan({{"model_id", model["id"]},
                       {"center_mm", w["center_mm"]},
                       {"use_outer_normal", true},
                       {"radius_mm", 6},
                       {"depth_per_turn_mm", 1.0}});
  ASSERT_TRUE(p.contains("id"));
  const json s = mill(p["id"]);
  const json& truth = s["truth"];
  ASSERT_TRUE(truth.is_object()) << s.dump().substr(0, 800);
  EXPECT_EQ(truth["truth_source"]["kind"], "mesh");
  EXPECT_EQ(truth["truth_source"]["model_id"], model["id"]);
  EXPECT_GT(truth["removed_mm3"].get<double>(), 100.0);
}

// Every file of `dir` (not recursive) in a .zip, as an upload's bytes.
std::string zip_folder(const std::filesystem::path& dir, const std::filesystem::path& zip_path) {
  int err = 0;
  zip_t* z = zip_open(zip_path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  for (const auto& e : std::filesystem::directory_iterator(dir))
    zip_file_add(z, e.path().filename().c_str(), zip_source_file(z, e.path().c_str(), 0, -1), 0);
  zip_close(z);
  return slurp(zip_path);
}

// Issue #18's measurement, through REST: headsq.mha written as DICOM slices (the same voxels;
// unsigned values with intercept −1024, shuffled files) read 30 mm off along y (rows flipped)
// and, oblique, identical to the straight one. Now the straight series must plan the same bone
// at the same point, and the oblique one (its axes turned 30° about z and 10° about x, its
// origin moved) the same bone at the same anatomical site — the .mha's point carried over.
TEST_F(RealAnatomy, DicomOfHeadsqStraightOrObliquePlansTheBoneTheMhaPlans) {
  const auto headsq = std::string(CRANIO_SHARED_DATA) + "/ct/headsq.mha";
  const geometry::ScalarVolume v =
      geometry::read_volume(headsq, geometry::VolumeFormat::kMetaImage);
  const json mha = upload(slurp(headsq), "name=headsq.mha&iso_hu=1150");
  const Eigen::Vector3d site_mha(128.548, 20.6398, 16.0);
  const json reference = plan({{"model_id", mha["id"]},
                               {"center_mm", {site_mha.x(), site_mha.y(), site_mha.z()}},
                               {"use_outer_normal", true},
                               {"radius_mm", 4},
                               {"depth_per_turn_mm", 1.5}});
  ASSERT_TRUE(reference.contains("summary"));
  for (const bool oblique : {false, true}) {
    SeriesGeometry g;
    g.cols = v.dims[0];
    g.rows = v.dims[1];
    g.slices = v.dims[2];
    g.sx = v.spacing_mm.x();
    g.sy = v.spacing_mm.y();
    g.sz = v.spacing_mm.z();
    g.axes = oblique
                 ? Eigen::Matrix3d(Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitX()))
                 : Eigen::Matrix3d::Identity();
    g.first = oblique ? Eigen::Vector3d(-40, 25, 310) : v.origin_mm;
    g.series_uid = oblique ? "1.2.826.0.1.3680043.9.7307.2.2" : "1.2.826.0.1.3680043.9.7307.2.1";
    const auto folder = dir_->path() / (oblique ? "dicom-oblique" : "dicom-straight");
    write_dicom_series(folder, g, "IM", oblique ? 11 : 12,
                       [&](int i, int j, int k, const Eigen::Vector3d&) {
                         return v.values[(static_cast<size_t>(k) * g.rows + j) * g.cols + i];
                       });
    const json dicom =
        upload(zip_folder(folder, folder.string() + ".zip"), "name=headsq-dicom.zip&iso_hu=1150");
    ASSERT_EQ(dicom.value("format", ""), "dicom-zip") << dicom.dump().substr(0, 400);
    // The .mha's point, carried by the series' own geometry into the patient frame.
    const Eigen::Vector3d site = g.first + g.axes * (site_mha - v.origin_mm);
    const json p = plan({{"model_id", dicom["id"]},
                         {"center_mm", {site.x(), site.y(), site.z()}},
                         {"use_outer_normal", true},
                         {"radius_mm", 4},
                         {"depth_per_turn_mm", 1.5}});
    ASSERT_TRUE(p.contains("summary")) << (oblique ? "oblique: " : "straight: ") << p.dump();
    for (const char* key : {"thickness_min_mm", "thickness_mean_mm", "thickness_max_mm"})
      EXPECT_NEAR(p["summary"][key].get<double>(), reference["summary"][key].get<double>(), 0.3)
          << (oblique ? "oblique " : "straight ") << key;
  }
}

}  // namespace
}  // namespace cranio::testing
