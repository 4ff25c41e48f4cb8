// The same real CT in each volume format the importer takes gives the same bone surface.
// The NIfTI and .mhd + raw files are written here with VTK's own writers from headsq.mha.
#include <gtest/gtest.h>
#include <vtkMetaImageReader.h>
#include <vtkMetaImageWriter.h>
#include <vtkNIFTIImageWriter.h>
#include <vtkNew.h>
#include <zip.h>

#include <fstream>
#include <sstream>

#include "geometry/model_import.h"
#include "test_dir.h"

namespace cranio::geometry {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class VolumeFormats : public ::testing::Test {
 protected:
  void SetUp() override {
    reader_->SetFileName(CRANIO_SHARED_DATA "/ct/headsq.mha");
    reader_->Update();
    options_.iso_hu = 1150;
    reference_ =
        import_model(slurp(CRANIO_SHARED_DATA "/ct/headsq.mha"), "headsq.mha", "", options_)
            .mesh.triangle_count();
    ASSERT_GT(reference_, 10000u);
  }
  vtkNew<vtkMetaImageReader> reader_;
  ImportOptions options_;
  size_t reference_ = 0;
  testing::TempDir dir_;
};

TEST_F(VolumeFormats, NiftiAndGzippedNiftiGiveTheSameSurface) {
  for (const std::string name : {"head.nii", "head.nii.gz"}) {
    vtkNew<vtkNIFTIImageWriter> writer;
    writer->SetInputConnection(reader_->GetOutputPort());
    writer->SetFileName((dir_.path() / name).c_str());
    writer->Write();
    const auto m = import_model(slurp(dir_.path() / name), name, "", options_);
    EXPECT_EQ(m.kind, "ct");
    EXPECT_EQ(m.format, name == "head.nii" ? "nii" : "nii.gz");
    EXPECT_EQ(m.mesh.triangle_count(), reference_) << name;
    // Detected from the bytes alone too.
    EXPECT_EQ(import_model(slurp(dir_.path() / name), "", "", options_).mesh.triangle_count(),
              reference_);
  }
}

TEST_F(VolumeFormats, ZipOfMhdAndRawGivesTheSameSurface) {
  vtkNew<vtkMetaImageWriter> writer;
  writer->SetInputConnection(reader_->GetOutputPort());
  writer->SetFileName((dir_.path() / "head.mhd").c_str());
  writer->SetRAWFileName((dir_.path() / "head.raw").c_str());
  writer->SetCompression(false);
  writer->Write();
  // The header names its data file relative to itself; zip both, in a sub-folder.
  const fs::path zip_path = dir_.path() / "head.zip";
  int err = 0;
  zip_t* z = zip_open(zip_path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  ASSERT_NE(z, nullptr);
  for (const std::string name : {"head.mhd", "head.raw"}) {
    zip_source_t* src = zip_source_file(z, (dir_.path() / name).c_str(), 0, -1);
    ASSERT_GE(zip_file_add(z, ("series/" + name).c_str(), src, ZIP_FL_OVERWRITE), 0);
  }
  ASSERT_EQ(zip_close(z), 0);
  const auto m = import_model(slurp(zip_path), "head.zip", "", options_);
  EXPECT_EQ(m.format, "mhd-zip");
  EXPECT_EQ(m.mesh.triangle_count(), reference_);
}

TEST_F(VolumeFormats, AZipWithoutAVolumeIsAClearError) {
  const fs::path zip_path = dir_.path() / "junk.zip";
  std::ofstream(dir_.path() / "notes.txt") << "not a DICOM slice";
  int err = 0;
  zip_t* z = zip_open(zip_path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  zip_file_add(z, "notes.txt", zip_source_file(z, (dir_.path() / "notes.txt").c_str(), 0, -1), 0);
  zip_close(z);
  try {
    import_model(slurp(zip_path), "junk.zip", "", options_);
    FAIL();
  } catch (const ImportError& e) {
    EXPECT_EQ(e.code(), "not_dicom") << e.what();  // GDCM found no slice in it
  }
}

}  // namespace
}  // namespace cranio::geometry
