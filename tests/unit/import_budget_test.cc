// Imports refuse what would exhaust the machine, from what the file declares, before the
// allocation: a zip bomb, an archive of too many entries, a CT header declaring 1024³ voxels.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <zip.h>

#include <chrono>

#include "geometry/model_import.h"
#include "zero_zip.h"

namespace cranio::geometry {
namespace {

long peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024;
}

std::string import_error_code(const std::string& bytes, const std::string& name) {
  try {
    import_model(bytes, name, "", ImportOptions{});
  } catch (const ImportError& e) {
    return e.code() + ": " + e.what();
  }
  return "accepted";
}

TEST(ImportBudget, TheZipMadeByTheTestIsARealZip) {
  // 32 MiB of zeros is within every budget: libzip inflates it and the CRC holds, so the
  // bomb below is refused for its size and not because it is malformed.
  const std::string small = testing::zero_zip(32u << 20);
  const std::string err = import_error_code(small, "zeros.zip");
  EXPECT_EQ(err.rfind("not_dicom", 0), 0u) << err;  // unpacked; not a DICOM series
}

TEST(ImportBudget, TwoGibOfZerosInTwoMibIsRefusedAtOnceWithoutInflating) {
  const std::string bomb = testing::zero_zip(2048ull << 20);
  ASSERT_LT(bomb.size(), 4u << 20);
  const long rss_before = peak_rss_mib();
  const auto t0 = std::chrono::steady_clock::now();
  const std::string err = import_error_code(bomb, "bomb.zip");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(err.rfind("too_large", 0), 0u) << err;
  EXPECT_NE(err.find("inflates"), std::string::npos) << err;
  EXPECT_LT(peak_rss_mib() - rss_before, 64) << "it allocated what the zip declared";
  EXPECT_LT(s, 3.0);
}

TEST(ImportBudget, AZipThatUnderstatesItsSizeIsStoppedWhileInflating) {
  // Declares 1 MiB, holds 2 GiB: the bytes that come out are counted, not the declaration.
  const std::string liar = testing::zero_zip(2048ull << 20, 1u << 20);
  const long rss_before = peak_rss_mib();
  const std::string err = import_error_code(liar, "liar.zip");
  EXPECT_TRUE(err.rfind("too_large", 0) == 0 || err.rfind("parse_failed", 0) == 0) << err;
  EXPECT_LT(peak_rss_mib() - rss_before, 64);
}

TEST(ImportBudget, TooManyEntriesAreRefusedByCount) {
  zip_error_t zerr;
  zip_error_init(&zerr);
  zip_source_t* buffer = zip_source_buffer_create(nullptr, 0, 0, &zerr);
  zip_t* z = zip_open_from_source(buffer, ZIP_TRUNCATE, &zerr);
  ASSERT_NE(z, nullptr);
  zip_source_keep(buffer);
  for (int i = 0; i < 5000; ++i) {
    std::string name = std::to_string(i);  // (not "s" + …: g++ 12 warns falsely, -Wrestrict)
    name += ".dcm";
    zip_file_add(z, name.c_str(), zip_source_buffer(z, "x", 1, 0), 0);
  }
  ASSERT_EQ(zip_close(z), 0);
  zip_source_open(buffer);
  zip_source_seek(buffer, 0, SEEK_END);
  const zip_int64_t size = zip_source_tell(buffer);
  zip_source_seek(buffer, 0, SEEK_SET);
  std::string bytes(static_cast<size_t>(size), '\0');
  zip_source_read(buffer, bytes.data(), static_cast<zip_uint64_t>(size));
  zip_source_close(buffer);
  zip_source_free(buffer);
  const std::string err = import_error_code(bytes, "many.zip");
  EXPECT_EQ(err.rfind("too_large", 0), 0u) << err;
  EXPECT_NE(err.find("5000 entries"), std::string::npos) << err;
}

TEST(ImportBudget, ACtHeaderDeclaring1024CubedFloatsIsRefusedBeforeReading) {
  std::string mha =
      "ObjectType = Image\nNDims = 3\nDimSize = 1024 1024 1024\nElementType = MET_FLOAT\n"
      "ElementSpacing = 1 1 1\nElementDataFile = LOCAL\n";
  mha += std::string(1 << 20, '\0');
  const long rss_before = peak_rss_mib();
  const std::string err = import_error_code(mha, "big.mha");
  EXPECT_NE(err.find("1024×1024×1024"), std::string::npos) << err;
  EXPECT_LT(peak_rss_mib() - rss_before, 64);
}

TEST(ImportBudget, APlyHeaderDeclaringABillionVerticesIsRefusedBeforeAssimpAllocates) {
  // 1 KB that took assimp 70 s and 11.7 GB to refuse.
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1000000000\n"
      "property list uchar int vertex_indices\nend_header\n";
  ply.append(1000, '\0');
  const long rss_before = peak_rss_mib();
  const std::string err = import_error_code(ply, "big.ply");
  EXPECT_EQ(err.rfind("parse_failed", 0), 0u) << err;
  EXPECT_NE(err.find("PLY header declares"), std::string::npos) << err;
  EXPECT_LT(peak_rss_mib() - rss_before, 64);
  // Named as an STL, only assimp's STL reader sees the bytes (it refuses them as too short
  // for the facets they would declare), not the PLY reader.
  EXPECT_EQ(import_error_code(ply, "big.stl").rfind("parse_failed", 0), 0u);
  EXPECT_LT(peak_rss_mib() - rss_before, 64);
}

TEST(ImportBudget, AMetaImageHeaderThatHungVtkIsRefusedBeforeIt) {
  // fuzz_model_import, 2026-12-17: "NDims = -2" and VTK's MetaIO never returned (30 s).
  std::string mha =
      "ObjectType = Image\nNDims = -2\nDimSize = 4 4 4\nElementType = MET_SHORT\n"
      "ElementSpacing = 1 1 1\nElementDataFile = LOCAL\n";
  mha.append(128, '\0');  // (append: g++ 12 misreads "+ std::string(n, c)" here)
  const auto t0 = std::chrono::steady_clock::now();
  const std::string err = import_error_code(mha, "hang.mha");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  EXPECT_NE(err.find("NDims '-2' is not 2, 3 or 4"), std::string::npos) << err;
  std::string two = mha;
  two.replace(two.find("NDims = -2"), 10, "NDims = 3\n");
  two.replace(two.find("DimSize = 4 4 4"), 15, "DimSize = 4 4");
  EXPECT_NE(import_error_code(two, "short.mha").find("gives 2 sizes for NDims 3"),
            std::string::npos);
}

TEST(ImportBudget, APlyHeaderThatHungAssimpIsRefusedBeforeIt) {
  // fuzz_model_import (minimised by hand): a property name with bytes above 0x7f run into
  // end_header; assimp's PLY reader never returned.
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_\x91\x91\xf5"
      "end_header\n0 0 0\n30 0 0\n0 30 0\n3 0 1 2\n";
  const std::string err = import_error_code(ply, "hang.ply");
  EXPECT_NE(err.find("not printable ASCII"), std::string::npos) << err;
}

}  // namespace
}  // namespace cranio::geometry
