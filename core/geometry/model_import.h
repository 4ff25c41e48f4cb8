// One entry point for everything a surgeon may upload as a skull model: a mesh (STL, OBJ, PLY)
// or a CT volume (MetaImage .mha, NIfTI .nii/.nii.gz, a DICOM series as .zip). The format
// comes from the file name, else the media type, else the first bytes.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "geometry/ct_import.h"
#include "geometry/triangle_mesh.h"
#include "util/coded_error.h"

namespace cranio::geometry {

// Codes: "unsupported_format", "parse_failed", "too_large", "unknown_unit", "bad_unit",
// "no_surface", and a DICOM series' own (dicom_series.h: "several_series", "gantry_tilt", …).
class ImportError : public CodedError {
 public:
  using CodedError::CodedError;
};

// What a .zip may unpack to. A DICOM series of 2,000 slices of 512² int16 is 1 GiB, but CT
// series compress 2–5×; a zip of zeros 1000×. Defaults: the largest head CT we expect.
struct ZipBudget {
  int64_t max_entries = 4096;
  uint64_t max_total_bytes = 768ull << 20;
  double max_ratio = 50.0;                           // inflated / compressed, once above …
  uint64_t ratio_applies_above_bytes = 64ull << 20;  // … this many inflated bytes
};

struct ImportOptions {
  std::optional<std::string> unit;  // "mm", "cm", "m", "in" (meshes; CT is mm by definition)
  double iso_hu = 300.0;            // bone threshold for CT volumes (cortical bone)
  std::string series_uid;           // which DICOM series of a .zip holding several
};

struct ImportedModel {
  TriangleMesh mesh;   // mm
  std::string kind;    // "mesh" or "ct"
  std::string format;  // "stl", "obj", "ply", "mha", "nii", "nii.gz", "dicom-zip"
  double scale_to_mm = 1.0;
  nlohmann::json volume;  // CT only: dims, spacing_mm, value range, iso_hu
  // A DICOM series only: patient_id, patient_name, study_uid, series_uid, study_date,
  // modality — PHI, kept apart from `volume` so that a route can leave it out.
  nlohmann::json patient;
};

// Throws ImportError: "unsupported_format", "parse_failed", "unknown_unit", "bad_unit",
// "no_surface".
ImportedModel import_model(std::string_view bytes, std::string_view file_name,
                           std::string_view media_type, const ImportOptions& options);

// The voxels of an uploaded CT (the same bytes import_model took), for the simulator's truth.
// Throws ImportError.
ScalarVolume import_volume(std::string_view bytes, std::string_view file_name,
                           std::string_view media_type, const std::string& series_uid = "");

// The formats import_model understands, for error messages and the API docs.
const char* supported_formats();

}  // namespace cranio::geometry
