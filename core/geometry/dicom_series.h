// A DICOM CT series (a folder of single-frame slices) read with GDCM into a volume in the patient
// frame: DICOM LPS, mm. Slices are sorted by their position along the slice normal (the file
// order and Instance Number mean nothing), stored values become HU through each slice's rescale
// slope and intercept, and the volume's direction is the series' orientation — so an oblique
// acquisition lands where the patient was, not axis-aligned at the first slice.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "geometry/ct_import.h"
#include "util/coded_error.h"

namespace cranio::geometry {

// Codes: "not_dicom" (no readable slice), "several_series" (details.series lists them: choose
// one with series_uid), "unknown_series", "gantry_tilt", "inconsistent_series" (orientation,
// size or spacing differ between slices, duplicate positions), "unsupported_dicom" (multi-frame,
// colour, compressed data GDCM cannot decode).
class DicomError : public CodedError {
 public:
  using CodedError::CodedError;
};

struct DicomSeriesSummary {
  std::string series_uid, modality, description;
  int slices = 0;
};

// Every series in `dir` (searched recursively), in a stable order.
std::vector<DicomSeriesSummary> list_dicom_series(const std::filesystem::path& dir);

// Reads the series `series_uid` (empty: the only one) of `dir`. Throws DicomError.
ScalarVolume read_dicom_series(const std::filesystem::path& dir, const std::string& series_uid,
                               DicomIdentity* identity = nullptr);

}  // namespace cranio::geometry
