#include "geometry/model_import.h"

#include "geometry/dicom_series.h"

#include <unistd.h>
#include <zip.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "geometry/ct_import.h"
#include "geometry/mesh_io.h"
#include "util/format.h"
#include "util/hash.h"

namespace cranio::geometry {
namespace {

namespace fs = std::filesystem;

// Plausible sizes of a skull (or a part of one) in mm; outside this a mesh without a stated
// unit is probably in metres, centimetres or inches.
constexpr double kMinSkullExtentMm = 20.0;
constexpr double kMaxSkullExtentMm = 1000.0;

std::string lower(std::string_view s) {
  std::string out(s);
  for (auto& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool ends_with(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string detect(std::string_view bytes, std::string_view file_name,
                   std::string_view media_type) {
  const std::string name = lower(file_name);
  for (const char* ext : {".nii.gz", ".stl", ".obj", ".ply", ".mha", ".nii", ".zip"})
    if (ends_with(name, ext)) return std::string(ext + 1);
  if (ends_with(name, ".mhd"))
    throw ImportError("unsupported_format",
                      "a .mhd header needs its separate data file: upload a single-file .mha, or a "
                      ".zip holding both");
  MeshFormat mf;
  if (mesh_format_from_media_type(media_type, &mf)) return std::string(mesh_format_name(mf));
  const std::string media = lower(media_type.substr(0, media_type.find(';')));
  if (media == "application/zip" || media == "application/x-zip-compressed") return "zip";
  // Sniff.
  auto starts = [&](std::string_view magic) { return bytes.substr(0, magic.size()) == magic; };
  if (starts("PK\x03\x04")) return "zip";
  if (starts("\x1f\x8b")) return "nii.gz";
  if (bytes.size() > 348 && bytes.substr(344, 4) == std::string_view("n+1\0", 4)) return "nii";
  if (starts("ply")) return "ply";
  if (bytes.find("ObjectType") < 64 || starts("NDims")) return "mha";
  if (bytes.size() >= 84) {
    uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);
    if (84 + 50ull * n == bytes.size()) return "stl";  // binary STL: size is exact
  }
  if (starts("solid")) return "stl";
  if (bytes.substr(0, 4096).find("\nv ") != std::string_view::npos || starts("v ")) return "obj";
  throw ImportError("unsupported_format",
                    std::string("cannot tell the file's format; name it (e.g. ?name=skull.stl) or "
                                "send a media type. Supported: ") +
                        supported_formats());
}

double unit_scale(const std::string& unit) {
  if (unit == "mm") return 1.0;
  if (unit == "cm") return 10.0;
  if (unit == "m") return 1000.0;
  if (unit == "in") return 25.4;
  throw ImportError("bad_unit", "unit must be mm, cm, m or in, got '" + unit + "'",
                    {{"field", "unit"}});
}

// A scratch folder removed when it goes out of scope.
struct Scratch {
  fs::path path = fs::temp_directory_path() / ("cranio-import-" + random_hex(8));
  Scratch() { fs::create_directories(path); }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void write_file(const fs::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out)
    throw ImportError("parse_failed", "cannot write a temporary file for the volume reader");
}

struct ZipCloser {
  void operator()(zip_t* z) const { zip_discard(z); }
};
struct ZipFileCloser {
  void operator()(zip_file_t* f) const { zip_fclose(f); }
};

[[noreturn]] void too_large(const std::string& why, nlohmann::json details) {
  throw ImportError("too_large", "the .zip is refused before unpacking: " + why,
                    std::move(details));
}

// Unpacks a zip of DICOM slices (or an .mhd + raw pair) into `dir`; returns the .mhd if any.
// The budgets are checked on the sizes the archive declares, and again on the bytes that
// actually come out (a crafted archive may declare less than it inflates to).
std::optional<fs::path> unzip(std::string_view bytes, const fs::path& dir,
                              const ZipBudget& budget) {
  zip_error_t err;
  zip_error_init(&err);
  zip_source_t* src = zip_source_buffer_create(bytes.data(), bytes.size(), 0, &err);
  std::unique_ptr<zip_t, ZipCloser> archive(src ? zip_open_from_source(src, ZIP_RDONLY, &err)
                                                : nullptr);
  zip_error_fini(&err);
  if (!archive) {
    if (src) zip_source_free(src);
    throw ImportError("parse_failed", "the .zip cannot be opened");
  }
  const zip_int64_t n = zip_get_num_entries(archive.get(), 0);
  if (n > budget.max_entries)
    too_large(std::to_string(n) + " entries, more than " + std::to_string(budget.max_entries),
              {{"entries", n}, {"max_entries", budget.max_entries}});
  // The budget for everything it will inflate to: the absolute cap, and the ratio cap once
  // the archive is big enough for a ratio to mean something.
  const uint64_t ratio_cap = std::max<uint64_t>(
      budget.ratio_applies_above_bytes,
      static_cast<uint64_t>(budget.max_ratio * static_cast<double>(bytes.size())));
  const uint64_t cap = std::min(budget.max_total_bytes, ratio_cap);
  auto over_budget = [&](uint64_t total) {
    const bool by_ratio = total > ratio_cap;
    too_large(
        (by_ratio
             ? "it inflates more than " + fmt_number(budget.max_ratio) + "× (" +
                   std::to_string(total) + " bytes from " + std::to_string(bytes.size()) + ")"
             : "it inflates to more than " + std::to_string(budget.max_total_bytes) + " bytes"),
        {{"inflated_bytes_at_least", total},
         {"compressed_bytes", bytes.size()},
         {"max_total_bytes", budget.max_total_bytes},
         {"max_ratio", budget.max_ratio}});
  };
  uint64_t declared = 0;
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    if (zip_stat_index(archive.get(), static_cast<zip_uint64_t>(i), 0, &st) != 0) continue;
    if (st.valid & ZIP_STAT_SIZE) declared += st.size;
    if (declared > cap) over_budget(declared);
  }
  std::optional<fs::path> mhd;
  int files = 0;
  uint64_t inflated = 0;
  std::vector<char> chunk(1 << 20);
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    if (zip_stat_index(archive.get(), static_cast<zip_uint64_t>(i), 0, &st) != 0) continue;
    const std::string entry = st.name;
    if (entry.empty() || entry.back() == '/') continue;
    // Flatten: only the file name is used, so no entry can write outside `dir`.
    const std::string base = fs::path(entry).filename().string();
    if (base.empty() || base[0] == '.') continue;
    std::unique_ptr<zip_file_t, ZipFileCloser> f(
        zip_fopen_index(archive.get(), static_cast<zip_uint64_t>(i), 0));
    if (!f) throw ImportError("parse_failed", "cannot read '" + entry + "' from the .zip");
    // Series exported folder by folder reuse file names (IM000001 in each): a name already
    // taken gets the entry's index, so no slice overwrites another's.
    fs::path target = dir / base;
    if (fs::exists(target)) target = dir / (std::to_string(i) + "-" + base);
    std::ofstream out(target, std::ios::binary);
    for (;;) {
      const zip_int64_t got = zip_fread(f.get(), chunk.data(), chunk.size());
      if (got < 0) throw ImportError("parse_failed", "cannot read '" + entry + "' from the .zip");
      if (got == 0) break;
      inflated += static_cast<uint64_t>(got);
      if (inflated > cap) over_budget(inflated);
      out.write(chunk.data(), got);
    }
    if (!out)
      throw ImportError("parse_failed", "cannot write a temporary file for the volume reader");
    ++files;
    if (ends_with(lower(base), ".mhd") || ends_with(lower(base), ".mha")) mhd = dir / base;
  }
  if (files == 0) throw ImportError("parse_failed", "the .zip holds no files");
  return mhd;
}

}  // namespace

namespace {

// Puts an uploaded CT where VTK's readers can open it; `format` may become "mhd-zip" or
// "dicom-zip" for a .zip.
fs::path volume_path(std::string_view bytes, const Scratch& scratch, std::string* format,
                     VolumeFormat* vf) {
  fs::path path;
  *vf = VolumeFormat::kMetaImage;
  if (*format == "mha") {
    path = scratch.path / "volume.mha";
    write_file(path, bytes);
  } else if (*format == "nii" || *format == "nii.gz") {
    *vf = *format == "nii" ? VolumeFormat::kNifti : VolumeFormat::kNiftiGz;
    path = scratch.path / (*format == "nii" ? "volume.nii" : "volume.nii.gz");
    write_file(path, bytes);
  } else {  // zip
    const auto mhd = unzip(bytes, scratch.path, ZipBudget{});
    if (mhd) {
      path = *mhd;
      *format = "mhd-zip";
    } else {
      path = scratch.path;
      *vf = VolumeFormat::kDicomFolder;
      *format = "dicom-zip";
    }
  }
  return path;
}

}  // namespace

ScalarVolume import_volume(std::string_view bytes, std::string_view file_name,
                           std::string_view media_type, const std::string& series_uid) {
  if (bytes.empty()) throw ImportError("parse_failed", "the volume is empty");
  std::string format = detect(bytes, file_name, media_type);
  if (format == "stl" || format == "obj" || format == "ply")
    throw ImportError("unsupported_format", "a mesh is not a volume", {{"format", format}});
  Scratch scratch;
  VolumeFormat vf = VolumeFormat::kMetaImage;
  const fs::path path = volume_path(bytes, scratch, &format, &vf);
  try {
    return read_volume(path, vf, series_uid);
  } catch (const DicomError& e) {
    throw ImportError(e.code(), e.what(), e.details());
  } catch (const MeshIoError& e) {
    throw ImportError("parse_failed", e.what(), {{"format", format}});
  }
}

const char* supported_formats() {
  return "STL (binary or ASCII), OBJ, PLY meshes; CT as MetaImage .mha, NIfTI .nii/.nii.gz, or a "
         ".zip of a DICOM series (or of an .mhd with its data file)";
}

ImportedModel import_model(std::string_view bytes, std::string_view file_name,
                           std::string_view media_type, const ImportOptions& options) {
  if (bytes.empty()) throw ImportError("parse_failed", "the upload is empty");
  ImportedModel out;
  out.format = detect(bytes, file_name, media_type);
  const bool is_mesh = out.format == "stl" || out.format == "obj" || out.format == "ply";
  if (is_mesh) {
    out.kind = "mesh";
    MeshFormat mf;
    mesh_format_from_name("." + out.format, &mf);
    try {
      out.mesh = read_mesh(bytes, mf);
    } catch (const MeshIoError& e) {
      throw ImportError("parse_failed", e.what(), {{"format", out.format}});
    }
    const double extent = bounding_box(out.mesh).extent_mm().maxCoeff();
    if (options.unit) {
      out.scale_to_mm = unit_scale(*options.unit);
    } else if (extent < kMinSkullExtentMm || extent > kMaxSkullExtentMm) {
      throw ImportError("unknown_unit",
                        "the model is " + fmt_number(extent) +
                            " units across, which is no skull in mm; say which unit it is in "
                            "(unit=mm, cm, m or in)",
                        {{"field", "unit"}, {"extent", extent}});
    }
    if (out.scale_to_mm != 1.0) scale(out.mesh, out.scale_to_mm);
    return out;
  }
  out.kind = "ct";
  if (options.unit && *options.unit != "mm")
    throw ImportError("bad_unit", "CT volumes are in mm by definition; omit unit",
                      {{"field", "unit"}});
  Scratch scratch;
  VolumeFormat vf = VolumeFormat::kMetaImage;
  const fs::path path = volume_path(bytes, scratch, &out.format, &vf);
  VolumeInfo info;
  if (!options.series_uid.empty() && vf != VolumeFormat::kDicomFolder)
    throw ImportError("bad_parameter", "series_uid applies to a .zip of DICOM series only",
                      {{"field", "series_uid"}, {"format", out.format}});
  try {
    out.mesh = ct_isosurface(path, vf, options.iso_hu, &info, options.series_uid);
  } catch (const DicomError& e) {
    throw ImportError(e.code(), e.what(), e.details());
  } catch (const MeshIoError& e) {
    throw ImportError("no_surface", e.what(), {{"format", out.format}, {"iso_hu", options.iso_hu}});
  }
  out.volume = {{"dims", {info.dims[0], info.dims[1], info.dims[2]}},
                {"spacing_mm", {info.spacing_mm[0], info.spacing_mm[1], info.spacing_mm[2]}},
                {"value_range", {info.min_value, info.max_value}},
                {"iso_hu", options.iso_hu},
                {"origin_mm", {info.origin_mm.x(), info.origin_mm.y(), info.origin_mm.z()}},
                {"direction",
                 {info.direction(0, 0), info.direction(0, 1), info.direction(0, 2),
                  info.direction(1, 0), info.direction(1, 1), info.direction(1, 2),
                  info.direction(2, 0), info.direction(2, 1), info.direction(2, 2)}},
                {"frame", "patient (DICOM LPS), mm"}};
  if (!options.series_uid.empty()) out.volume["series_uid"] = options.series_uid;
  if (vf == VolumeFormat::kDicomFolder) {
    const DicomIdentity& d = info.dicom;
    out.patient = {{"patient_id", d.patient_id}, {"patient_name", d.patient_name},
                   {"study_uid", d.study_uid},   {"series_uid", d.series_uid},
                   {"study_date", d.study_date}, {"modality", d.modality}};
  }
  return out;
}

}  // namespace cranio::geometry
