// CT volumes in the patient frame (DICOM LPS, mm). DICOM series written here with GDCM from a
// skull-like object of known geometry (a bone shell and, off-centre, a solid nub that tells a
// mirror from the truth) — straight, oblique, shuffled files, slices stored in descending order,
// a tilted gantry, two series in one folder — and a NIfTI file with an oblique qform (RAS) and a
// rescale, read back: every one must put the bone where the patient's is.
#include "geometry/dicom_series.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <random>

#include "dicom_writer.h"
#include "geometry/ct_import.h"

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNIFTIImageWriter.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkUnsignedShortArray.h>

namespace cranio::geometry {
namespace {

namespace fs = std::filesystem;

// The object, patient frame (LPS, mm): a shell of cortical bone (1200 HU) between radii 24 and
// 29 mm round C, a solid nub of radius 6 mm at C + (0, 14, 12), soft tissue (40 HU) inside,
// air (−1000 HU) outside.
const Eigen::Vector3d kCentre(-12.5, 31.0, 140.0);
const Eigen::Vector3d kNub = kCentre + Eigen::Vector3d(0, 14, 12);

double hu_at(const Eigen::Vector3d& p) {
  const double r = (p - kCentre).norm();
  if ((p - kNub).norm() < 6 || (r >= 24 && r <= 29)) return 1200;
  return r < 24 ? 40 : -1000;
}

using cranio::testing::SeriesGeometry;

// The object's series: its first slice at the object's corner unless the geometry says else.
SeriesGeometry object_series() {
  SeriesGeometry g;
  g.first = kCentre - Eigen::Vector3d(36, 35, 33);
  return g;
}

void write_series(const fs::path& dir, const SeriesGeometry& g, const std::string& prefix,
                  uint64_t shuffle_seed) {
  cranio::testing::write_dicom_series(
      dir, g, prefix, shuffle_seed,
      [](int, int, int, const Eigen::Vector3d& p) { return hu_at(p); });
}

// The value of the volume read at a patient point (nearest voxel; NaN outside).
double value_at(const ScalarVolume& v, const Eigen::Vector3d& p) {
  const Eigen::Vector3d index =
      (v.direction.transpose() * (p - v.origin_mm)).cwiseQuotient(v.spacing_mm);
  int ijk[3];
  for (int a = 0; a < 3; ++a) {
    ijk[a] = static_cast<int>(std::lround(index[a]));
    if (ijk[a] < 0 || ijk[a] >= v.dims[static_cast<size_t>(a)]) return std::nan("");
  }
  return v.values[(static_cast<size_t>(ijk[2]) * v.dims[1] + ijk[1]) * v.dims[0] + ijk[0]];
}

class PatientFrame : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cranio-dicom-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Reads the series back and checks the bone lands where the patient's is.
  void expect_patient_frame(const SeriesGeometry& g) {
    DicomIdentity id;
    const ScalarVolume v = read_dicom_series(dir_, "", &id);
    EXPECT_EQ(id.series_uid, g.series_uid);
    EXPECT_EQ(id.patient_id, "CRANIO-TEST-7");
    EXPECT_EQ(v.dims[0], g.cols);
    EXPECT_EQ(v.dims[1], g.rows);
    EXPECT_EQ(v.dims[2], g.slices);
    EXPECT_NEAR(v.spacing_mm.x(), g.sx, 1e-6);
    EXPECT_NEAR(v.spacing_mm.y(), g.sy, 1e-6);
    EXPECT_NEAR(v.spacing_mm.z(), g.sz, 1e-4);
    EXPECT_NEAR((v.direction.transpose() * v.direction - Eigen::Matrix3d::Identity()).norm(), 0,
                1e-6);
    // HU, from unsigned stored values: the nub, the shell, inside, and the nub's mirror images.
    EXPECT_NEAR(value_at(v, kNub), 1200, 1e-3);
    EXPECT_NEAR(value_at(v, kCentre + Eigen::Vector3d(26.5, 0, 0)), 1200, 1e-3);
    EXPECT_NEAR(value_at(v, kCentre), 40, 1e-3);
    EXPECT_NEAR(value_at(v, kCentre + Eigen::Vector3d(0, -14, 12)), 40, 1e-3);  // y mirrored
    EXPECT_NEAR(value_at(v, kCentre + Eigen::Vector3d(0, 14, -12)), 40, 1e-3);  // z mirrored
    // The bone surface from the same series, in the same frame: its extent round C and the nub.
    VolumeInfo info;
    const TriangleMesh mesh = ct_isosurface(dir_, VolumeFormat::kDicomFolder, 300, &info);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    // The nub's point nearest the centre lies in soft tissue, 12.4 mm from C: a surface vertex
    // is there only if the nub is; its mirror images (y or z negated about C) must have none.
    const Eigen::Vector3d u = (kNub - kCentre).normalized();
    const Eigen::Vector3d tip = kNub - 6 * u;
    const Eigen::Vector3d tip_y = kCentre + Eigen::Vector3d(1, -1, 1).cwiseProduct(tip - kCentre);
    const Eigen::Vector3d tip_z = kCentre + Eigen::Vector3d(1, 1, -1).cwiseProduct(tip - kCentre);
    double at_tip = 1e9, at_mirror = 1e9;
    for (const auto& p : mesh.vertices_mm) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      at_tip = std::min(at_tip, (p - tip).norm());
      at_mirror = std::min({at_mirror, (p - tip_y).norm(), (p - tip_z).norm()});
    }
    for (int a = 0; a < 3; ++a) {
      // The shell's outer surface is at 29 mm round C; the nub (to 6 + 14/12 mm) stays inside it.
      EXPECT_NEAR(lo[a], kCentre[a] - 29, 0.5) << "axis " << a;
      EXPECT_NEAR(hi[a], kCentre[a] + 29, 0.5) << "axis " << a;
    }
    EXPECT_LT(at_tip, 0.5) << "the nub's surface is where the patient's nub is";
    EXPECT_GT(at_mirror, 2.0) << "no surface where a mirror image would put the nub";
  }
  fs::path dir_;
};

TEST_F(PatientFrame, AStraightSeriesInShuffledFilesLandsInThePatientFrame) {
  SeriesGeometry g = object_series();
  write_series(dir_, g, "IM", 1);
  expect_patient_frame(g);
}

TEST_F(PatientFrame, AnObliqueSeriesKeepsItsOrientation) {
  SeriesGeometry g = object_series();
  g.axes = (Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(-12 * M_PI / 180, Eigen::Vector3d::UnitX()))
               .toRotationMatrix();
  g.first = kCentre - g.axes * Eigen::Vector3d(36, 35, 33);
  write_series(dir_, g, "slice-", 2);
  expect_patient_frame(g);
}

TEST_F(PatientFrame, SlicesStoredAgainstTheNormalAreSortedByPosition) {
  SeriesGeometry g = object_series();
  g.descending = true;
  g.first = kCentre + Eigen::Vector3d(-36, -35, 33);  // the top slice first
  write_series(dir_, g, "x", 3);
  expect_patient_frame(g);
}

TEST_F(PatientFrame, AGantryTiltIsRefusedByName) {
  SeriesGeometry g = object_series();
  g.tilt_mm_per_slice = 0.25;  // 12° at 1.2 mm slices
  write_series(dir_, g, "t", 4);
  try {
    read_dicom_series(dir_, "");
    FAIL() << "a tilted series was read as a box";
  } catch (const DicomError& e) {
    EXPECT_EQ(e.code(), "gantry_tilt");
    EXPECT_NEAR(e.details().at("tilt_deg").get<double>(), 11.8, 0.5);
  }
}

TEST_F(PatientFrame, TwoSeriesAreListedAndOneIsChosenByItsUid) {
  SeriesGeometry a = object_series(), b = object_series();
  b.series_uid = "1.2.826.0.1.3680043.9.7307.1.2";
  b.slices = 30;
  write_series(dir_ / "a", a, "a", 5);
  write_series(dir_ / "b", b, "b", 6);
  try {
    read_dicom_series(dir_, "");
    FAIL() << "two series were read as one";
  } catch (const DicomError& e) {
    EXPECT_EQ(e.code(), "several_series");
    ASSERT_EQ(e.details().at("series").size(), 2u);
    EXPECT_EQ(e.details()["series"][0]["series_uid"], a.series_uid);
    EXPECT_EQ(e.details()["series"][1]["slices"], 30);
  }
  EXPECT_EQ(list_dicom_series(dir_).size(), 2u);
  EXPECT_EQ(read_dicom_series(dir_, b.series_uid).dims[2], 30);
  EXPECT_EQ(read_dicom_series(dir_, a.series_uid).dims[2], a.slices);
  try {
    read_dicom_series(dir_, "1.2.3");
    FAIL();
  } catch (const DicomError& e) {
    EXPECT_EQ(e.code(), "unknown_series");
  }
}

TEST_F(PatientFrame, AFolderWithoutDicomSaysSo) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "notes.txt") << "not an image";
  try {
    read_dicom_series(dir_, "");
    FAIL();
  } catch (const DicomError& e) {
    EXPECT_EQ(e.code(), "not_dicom");
  }
}

// NIfTI: the object sampled on a grid whose qform turns it 25° about x and shifts it, in RAS;
// stored as unsigned values with scl_inter −1024. Read back, it must be where the patient is
// (LPS: x and y negated), in HU — the voxels and the bone surface both.
TEST_F(PatientFrame, ANiftiQformIsHonouredAndItsRescaleApplied) {
  fs::create_directories(dir_);
  const Eigen::Matrix3d r_ras =
      Eigen::AngleAxisd(25 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d ras_to_lps = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  const Eigen::Vector3d spacing(0.8, 0.9, 1.1);
  const int n[3] = {80, 76, 70};
  // The grid's first voxel at the object's corner: t (RAS) chosen so that it is.
  const Eigen::Vector3d first_lps = kCentre - ras_to_lps * r_ras * Eigen::Vector3d(32, 34, 38);
  const Eigen::Vector3d t_ras = ras_to_lps * first_lps;
  vtkNew<vtkImageData> image;
  image->SetDimensions(n[0], n[1], n[2]);
  image->SetSpacing(spacing.x(), spacing.y(), spacing.z());
  image->SetOrigin(0, 0, 0);
  vtkNew<vtkUnsignedShortArray> values;
  values->SetNumberOfValues(vtkIdType{n[0]} * n[1] * n[2]);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const Eigen::Vector3d x = Eigen::Vector3d(i, j, k).cwiseProduct(spacing);
        const Eigen::Vector3d p_lps = ras_to_lps * (r_ras * x + t_ras);
        values->SetValue((vtkIdType{k} * n[1] + j) * n[0] + i,
                         static_cast<unsigned short>(hu_at(p_lps) + 1024));
      }
  image->GetPointData()->SetScalars(values);
  vtkNew<vtkMatrix4x4> qform;
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) qform->SetElement(a, b, r_ras(a, b));
    qform->SetElement(a, 3, t_ras[a]);
  }
  vtkNew<vtkNIFTIImageWriter> writer;
  writer->SetInputData(image);
  writer->SetQFormMatrix(qform);
  writer->SetRescaleIntercept(-1024);
  writer->SetRescaleSlope(1);
  const fs::path file = dir_ / "head.nii";
  writer->SetFileName(file.c_str());
  writer->Write();

  const ScalarVolume v = read_volume(file, VolumeFormat::kNifti);
  EXPECT_NEAR((v.direction - ras_to_lps * r_ras).norm(), 0, 1e-5);
  EXPECT_NEAR((v.origin_mm - first_lps).norm(), 0, 1e-3);
  EXPECT_NEAR(value_at(v, kNub), 1200, 1e-3);
  EXPECT_NEAR(value_at(v, kCentre), 40, 1e-3);
  EXPECT_NEAR(value_at(v, kCentre + Eigen::Vector3d(0, -14, 12)), 40, 1e-3);  // y mirrored
  EXPECT_NEAR(value_at(v, kCentre + Eigen::Vector3d(0, 14, -12)), 40, 1e-3);  // z mirrored
  VolumeInfo info;
  const TriangleMesh mesh = ct_isosurface(file, VolumeFormat::kNifti, 300, &info);
  EXPECT_NEAR(info.min_value, -1000, 1e-6);  // in HU, not stored values
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const auto& p : mesh.vertices_mm) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(lo[a], kCentre[a] - 29, 0.6) << "axis " << a;
    EXPECT_NEAR(hi[a], kCentre[a] + 29, 0.6) << "axis " << a;
  }
}

}  // namespace
}  // namespace cranio::geometry
