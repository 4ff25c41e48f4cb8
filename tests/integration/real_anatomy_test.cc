// The simulator mills what was planned, through REST alone: an anatomical phantom's CT (made
// by cranio-phantom), VTK's real head CT headsq.mha, and the phantom's two-surface mesh are
// uploaded, planned on, and milled in a session on the sim hardware with no warning; the truth
// names the model it was computed on.
#include <openssl/evp.h>
#include <zip.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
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
  static const std::string& viewer_token() {
    static const std::string token = [] {
      auto r = request(port(), http::verb::post, "/api/v1/tokens", admin_,
                       json{{"name", "wall"}, {"role", "viewer"}}.dump());
      EXPECT_EQ(r.status, 201) << r.body;
      return r.body_json().value("token", "");
    }();
    return token;
  }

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
      if (st == "done" || st == "aborted" || st == "fault") {
        std::cout << "session " << id << " ended " << st << ": " << s.value("reason", "") << "\n";
        return s;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "session did not end: " << s.dump();
    return s;
  }
  static json first_window() { return phantom_["windows"][0]; }
  // headsq.mha at its bone threshold, planned at the upper frontal surface (where the planner
  // plans on headsq, tests/unit/model_import_test) and milled: the ended session.
  static json mill_headsq_frontal() {
    const json model = upload(slurp(std::string(CRANIO_SHARED_DATA) + "/ct/headsq.mha"),
                              "name=headsq.mha&iso_hu=1150");
    const json p = plan({{"model_id", model["id"]},
                         {"center_mm", {128.548, 20.6398, 16.0}},
                         {"use_outer_normal", true},
                         {"radius_mm", 4},
                         {"depth_per_turn_mm", 1.5}});
    EXPECT_TRUE(p.contains("id"));
    return mill(p.value("id", int64_t{0}));
  }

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
  const json s = mill_headsq_frontal();
  const json& truth = s["truth"];
  ASSERT_TRUE(truth.is_object()) << s.dump().substr(0, 800);
  EXPECT_EQ(truth["truth_source"]["kind"], "ct");
  EXPECT_EQ(truth["truth_source"]["bone_threshold"], 1150.0);
  EXPECT_GT(truth["removed_mm3"].get<double>(), 10.0);
}

// Found 2026-12-24: this session ended in a fault, "joint limit: joint 7 at 174.0 deg", some
// 8 s into T_mod. The plan fixes the burr's turn about its own axis from the window's frame,
// and for this site and the default placement that started the flange near joint 7's end. The
// burr is round, so the session now turns it for the arm's joint margins when it is armed.
TEST_F(RealAnatomy, ASessionOnHeadsqEndsDoneNotAtAJointLimit) {
  const json s = mill_headsq_frontal();
  EXPECT_EQ(s["state"], "done") << s.value("reason", "");
  const json& twist = s["config"]["tool_twist"];
  ASSERT_TRUE(twist.is_object()) << s.dump().substr(0, 800);
  EXPECT_LT(twist["joint_margin_untwisted_deg"].get<double>(), 5.0) << "the site that faulted";
  EXPECT_NE(twist["psi_deg"].get<double>(), 0.0);
  EXPECT_GT(twist["joint_margin_deg"].get<double>(), 20.0);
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
    // Whose scan it is, for the planner; hidden from a viewer (PHI).
    EXPECT_EQ(dicom["patient"].value("patient_id", ""), "CRANIO-TEST-7")
        << dicom.dump(1).substr(0, 600);
    EXPECT_EQ(dicom["patient"].value("series_uid", ""), g.series_uid);
    EXPECT_EQ(dicom["patient"].value("modality", ""), "CT");
    const std::string path = "/api/v1/models/" + std::to_string(dicom["id"].get<int64_t>());
    const json seen_by_viewer = request(port(), http::verb::get, path, viewer_token()).body_json();
    EXPECT_FALSE(seen_by_viewer["patient"].contains("patient_id")) << seen_by_viewer["patient"];
    EXPECT_TRUE(seen_by_viewer["patient"].contains("hidden"));
    EXPECT_EQ(seen_by_viewer.dump().find(g.series_uid), std::string::npos)
        << "the series UID is PHI";
    const json listed =
        request(port(), http::verb::get, "/api/v1/models", viewer_token()).body_json();
    EXPECT_EQ(listed.dump().find("CRANIO-TEST-7"), std::string::npos) << "the list leaks PHI";
    EXPECT_EQ(request(port(), http::verb::get, path, admin_).body_json()["patient"]["patient_id"],
              "CRANIO-TEST-7");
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

// The surgeon's slice views, through REST: every pixel of each orientation shows the voxel its
// geometry says, windowed; a mesh model and bad parameters are refused by name.
TEST_F(RealAnatomy, CtSlicesShowTheVoxelsTheirGeometryNames) {
  const auto headsq = std::string(CRANIO_SHARED_DATA) + "/ct/headsq.mha";
  const geometry::ScalarVolume v =
      geometry::read_volume(headsq, geometry::VolumeFormat::kMetaImage);
  const json model = upload(slurp(headsq), "name=headsq.mha&iso_hu=1150");
  const std::string base = "/api/v1/models/" + std::to_string(model["id"].get<int64_t>());
  EXPECT_EQ(model["slice_href"], base + "/slice");
  const std::array<std::pair<const char*, int>, 3> axes = {
      {{"axial", v.dims[2]}, {"coronal", v.dims[1]}, {"sagittal", v.dims[0]}}};
  for (const auto& [axis, count] : axes) {
    auto r = request(port(), http::verb::get,
                     base + "/slice?axis=" + axis + "&index=" + std::to_string(count / 3) +
                         "&max_px=128&lo_hu=0&hi_hu=3000",
                     admin_);
    ASSERT_EQ(r.status, 200) << r.body.substr(0, 300);
    const json s = r.body_json();
    EXPECT_EQ(s["count"], count) << axis;
    const int w = s["width"], h = s["height"];
    EXPECT_LE(std::max(w, h), 128);
    const std::string b64 = s["pixels"];
    std::vector<unsigned char> px(b64.size());
    const int n = EVP_DecodeBlock(px.data(), reinterpret_cast<const unsigned char*>(b64.data()),
                                  static_cast<int>(b64.size()));
    ASSERT_GE(n, w * h);
    const auto vec3 = [](const json& a) { return Eigen::Vector3d(a[0], a[1], a[2]); };
    const Eigen::Vector3d corner = vec3(s["corner_mm"]), u = vec3(s["u_mm"]), vv = vec3(s["v_mm"]);
    int bone = 0;
    for (int row = 0; row < h; row += 7)
      for (int c = 0; c < w; c += 5) {
        const Eigen::Vector3d at = corner + c * u + row * vv;
        const Eigen::Vector3d ijk =
            (v.direction.transpose() * (at - v.origin_mm)).cwiseQuotient(v.spacing_mm);
        const auto idx = [&](int a) { return static_cast<size_t>(std::lround(ijk[a])); };
        ASSERT_LT(idx(0), size_t(v.dims[0]));
        ASSERT_LT(idx(1), size_t(v.dims[1]));
        ASSERT_LT(idx(2), size_t(v.dims[2]));
        const float hu =
            v.values[idx(0) + idx(1) * size_t(v.dims[0]) + idx(2) * size_t(v.dims[0] * v.dims[1])];
        const double expect = std::clamp(hu / 3000.0 * 255.0, 0.0, 255.0);
        EXPECT_NEAR(px[size_t(row * w + c)], expect, 0.51) << axis << " " << c << "," << row;
        bone += hu > 1150;
      }
    EXPECT_GT(bone, 0) << axis << ": the slice shows bone";
  }
  // The colour map of the real CT's isosurface, flat triangles and all (CGAL asserted on
  // them: a 500 until they were left out).
  auto th = request(port(), http::verb::get, model["thickness_href"].get<std::string>(), admin_);
  ASSERT_EQ(th.status, 200) << th.body.substr(0, 300);
  EXPECT_EQ(th.body.size(), 3 * model["stats"]["triangles"].get<size_t>() * sizeof(float));
  const auto refused = [&](const std::string& q, int status, const std::string& what) {
    auto r = request(port(), http::verb::get, base + "/slice?" + q, admin_);
    EXPECT_EQ(r.status, status) << q << ": " << r.body;
    EXPECT_NE(r.body.find(what), std::string::npos) << r.body;
  };
  refused("axis=transverse", 422, "\"parameter\":\"axis\"");
  refused("axis=axial&index=" + std::to_string(v.dims[2]), 422, "\"parameter\":\"index\"");
  refused("max_px=4", 422, "\"parameter\":\"max_px\"");
  refused("lo_hu=500&hi_hu=100", 422, "lo_hu must be below hi_hu");
  const json mesh = upload(slurp(dir_->path() / "a3.stl"), "name=anatomical-3.stl&unit=mm");
  auto r =
      request(port(), http::verb::get,
              "/api/v1/models/" + std::to_string(mesh["id"].get<int64_t>()) + "/slice", admin_);
  EXPECT_EQ(r.status, 409) << r.body;
  EXPECT_NE(r.body.find("not_a_ct"), std::string::npos) << r.body;
}

// The thickness colour map of the two-surface mesh: a value per STL corner, the vault's
// thickness where the surfaces face each other.
TEST_F(RealAnatomy, TheThicknessMapOfATwoSurfaceMeshReadsTheVault) {
  const json mesh = upload(slurp(dir_->path() / "a3.stl"), "name=anatomical-3.stl&unit=mm");
  const std::string href = mesh["thickness_href"];
  const auto t0 = Clock::now();
  auto r = request(port(), http::verb::get, href, admin_);
  const double first_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(r.status, 200) << r.body.substr(0, 300);
  const size_t triangles = mesh["stats"]["triangles"];
  ASSERT_EQ(r.body.size(), 3 * triangles * sizeof(float));
  std::vector<float> t(3 * triangles);
  std::memcpy(t.data(), r.body.data(), r.body.size());
  std::vector<float> known;
  for (float x : t)
    if (!std::isnan(x)) known.push_back(x);
  EXPECT_GT(known.size(), t.size() * 8 / 10) << "most of a closed two-surface skull has a wall";
  std::nth_element(known.begin(), known.begin() + known.size() / 2, known.end());
  // The anatomical phantom's vault is 3–12 mm thick (docs/simulator.md).
  EXPECT_GT(known[known.size() / 2], 3.0f);
  EXPECT_LT(known[known.size() / 2], 12.0f);
  std::cout << "thickness map: " << triangles << " triangles in " << first_s << " s, median "
            << known[known.size() / 2] << " mm\n";
  // Kept: the second request is the same bytes.
  auto again = request(port(), http::verb::get, href, admin_);
  EXPECT_EQ(again.body, r.body);
}

}  // namespace
}  // namespace cranio::testing
