#include "geometry/dicom_series.h"

#include <gdcmDirectory.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmPixelFormat.h>
#include <gdcmScanner.h>
#include <gdcmTag.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <locale>
#include <map>
#include <sstream>

namespace cranio::geometry {
namespace {

namespace fs = std::filesystem;

const gdcm::Tag kSeriesUid(0x0020, 0x000e), kPosition(0x0020, 0x0032), kOrientation(0x0020, 0x0037),
    kPixelSpacing(0x0028, 0x0030), kModality(0x0008, 0x0060), kDescription(0x0008, 0x103e),
    kPatientId(0x0010, 0x0020), kPatientName(0x0010, 0x0010), kStudyUid(0x0020, 0x000d),
    kStudyDate(0x0008, 0x0020), kFrames(0x0028, 0x0008);

// The largest volume read (as for the other formats, ct_import.cc): 512³ voxels.
constexpr int64_t kMaxVoxels = int64_t{512} * 512 * 512;

std::string trimmed(const char* value) {
  if (value == nullptr) return "";
  std::string s(value);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  while (!s.empty() && s.front() == ' ') s.erase(s.begin());
  return s;
}

// A multi-valued decimal string ("a\b\c") with exactly n finite numbers, else empty.
std::vector<double> numbers(const char* value, size_t n) {
  std::vector<double> out;
  std::string s = trimmed(value);
  std::replace(s.begin(), s.end(), '\\', ' ');
  std::istringstream in(s);
  in.imbue(std::locale::classic());
  for (double v; in >> v;) out.push_back(v);
  if (!in.eof() || out.size() != n) return {};
  for (double v : out)
    if (!std::isfinite(v)) return {};
  return out;
}

struct Scan {
  gdcm::Scanner scanner;
  std::map<std::string, std::vector<std::string>> files_by_series;
};

void scan(const fs::path& dir, Scan* out) {
  gdcm::Directory directory;
  directory.Load(dir.string(), true);
  for (const auto& tag : {kSeriesUid, kPosition, kOrientation, kPixelSpacing, kModality,
                          kDescription, kPatientId, kPatientName, kStudyUid, kStudyDate, kFrames})
    out->scanner.AddTag(tag);
  if (directory.GetFilenames().empty() || !out->scanner.Scan(directory.GetFilenames()))
    throw DicomError("not_dicom", "the upload holds no DICOM file");
  for (const auto& file : out->scanner.GetKeys()) {
    const std::string uid = trimmed(out->scanner.GetValue(file.c_str(), kSeriesUid));
    if (!uid.empty()) out->files_by_series[uid].push_back(file);
  }
  if (out->files_by_series.empty())
    throw DicomError("not_dicom", "no DICOM image with a Series Instance UID in the upload");
}

struct Slice {
  std::string file;
  Eigen::Vector3d position;
  double along_normal = 0;
};

// Copies one slice's stored values, as HU, into out (cols × rows, x fastest).
void read_slice(const Slice& slice, unsigned cols, unsigned rows, float* out) {
  gdcm::ImageReader reader;
  reader.SetFileName(slice.file.c_str());
  const std::string name = fs::path(slice.file).filename().string();
  if (!reader.Read())
    throw DicomError("unsupported_dicom", "slice '" + name + "' has no readable image");
  const gdcm::Image& image = reader.GetImage();
  if (image.GetNumberOfDimensions() == 3 && image.GetDimension(2) > 1)
    throw DicomError("unsupported_dicom",
                     "slice '" + name +
                         "' is multi-frame (enhanced CT): not read yet; export the "
                         "series as single-frame slices");
  if (image.GetDimension(0) != cols || image.GetDimension(1) != rows)
    throw DicomError("inconsistent_series",
                     "slice '" + name + "' is " + std::to_string(image.GetDimension(0)) + "×" +
                         std::to_string(image.GetDimension(1)) + ", the series' first is " +
                         std::to_string(cols) + "×" + std::to_string(rows));
  const gdcm::PixelFormat& pf = image.GetPixelFormat();
  if (pf.GetSamplesPerPixel() != 1 ||
      image.GetPhotometricInterpretation() != gdcm::PhotometricInterpretation::MONOCHROME2)
    throw DicomError("unsupported_dicom",
                     "slice '" + name + "' is not a grey-scale (MONOCHROME2) image");
  const size_t n = size_t{cols} * rows;
  // Uncompressed pixel data must hold the declared pixels: GDCM's buffer length is computed
  // from the declared size, and a short element would be padded (or over-read).
  if (const gdcm::ByteValue* raw = image.GetDataElement().GetByteValue();
      raw && raw->GetLength() < n * pf.GetPixelSize())
    throw DicomError("unsupported_dicom", "slice '" + name + "' holds " +
                                              std::to_string(raw->GetLength()) +
                                              " bytes of pixels; its size needs " +
                                              std::to_string(n * pf.GetPixelSize()));
  std::vector<char> buffer(image.GetBufferLength());
  if (!image.GetBuffer(buffer.data()))
    throw DicomError("unsupported_dicom", "slice '" + name + "': its pixel data cannot be decoded");
  const double slope = image.GetSlope(), intercept = image.GetIntercept();
  if (!std::isfinite(slope) || !std::isfinite(intercept) || slope == 0)
    throw DicomError("unsupported_dicom",
                     "slice '" + name + "' has no usable Rescale Slope / Intercept");
  auto convert = [&](auto sample) {
    using T = decltype(sample);
    if (buffer.size() < n * sizeof(T))
      throw DicomError("unsupported_dicom",
                       "slice '" + name + "' holds fewer pixels than its size");
    for (size_t i = 0; i < n; ++i) {
      T v;
      std::memcpy(&v, buffer.data() + i * sizeof(T), sizeof(T));
      out[i] = static_cast<float>(slope * static_cast<double>(v) + intercept);
      if (!std::isfinite(out[i]))
        throw DicomError("unsupported_dicom", "slice '" + name + "' holds a non-finite value");
    }
  };
  switch (pf.GetScalarType()) {
    case gdcm::PixelFormat::UINT8:
      convert(uint8_t{});
      break;
    case gdcm::PixelFormat::INT8:
      convert(int8_t{});
      break;
    case gdcm::PixelFormat::UINT16:
      convert(uint16_t{});
      break;
    case gdcm::PixelFormat::INT16:
      convert(int16_t{});
      break;
    case gdcm::PixelFormat::UINT32:
      convert(uint32_t{});
      break;
    case gdcm::PixelFormat::INT32:
      convert(int32_t{});
      break;
    case gdcm::PixelFormat::FLOAT32:
      convert(float{});
      break;
    case gdcm::PixelFormat::FLOAT64:
      convert(double{});
      break;
    default:
      throw DicomError("unsupported_dicom", "slice '" + name + "' has pixels of " +
                                                std::to_string(pf.GetBitsAllocated()) +
                                                " bits this reader does not handle");
  }
}

}  // namespace

std::vector<DicomSeriesSummary> list_dicom_series(const fs::path& dir) {
  Scan s;
  scan(dir, &s);
  std::vector<DicomSeriesSummary> out;
  for (const auto& [uid, files] : s.files_by_series) {
    DicomSeriesSummary d;
    d.series_uid = uid;
    d.modality = trimmed(s.scanner.GetValue(files.front().c_str(), kModality));
    d.description = trimmed(s.scanner.GetValue(files.front().c_str(), kDescription));
    d.slices = static_cast<int>(files.size());
    out.push_back(d);
  }
  return out;
}

ScalarVolume read_dicom_series(const fs::path& dir, const std::string& series_uid,
                               DicomIdentity* identity) {
  Scan s;
  scan(dir, &s);
  if (series_uid.empty() && s.files_by_series.size() > 1) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& [uid, files] : s.files_by_series) {
      list.push_back(
          {{"series_uid", uid},
           {"slices", files.size()},
           {"modality", trimmed(s.scanner.GetValue(files.front().c_str(), kModality))},
           {"description", trimmed(s.scanner.GetValue(files.front().c_str(), kDescription))}});
    }
    throw DicomError("several_series",
                     "the upload holds " + std::to_string(s.files_by_series.size()) +
                         " DICOM series: choose one with series_uid",
                     {{"field", "series_uid"}, {"series", list}});
  }
  const auto found =
      series_uid.empty() ? s.files_by_series.begin() : s.files_by_series.find(series_uid);
  if (found == s.files_by_series.end())
    throw DicomError("unknown_series", "no series '" + series_uid + "' in the upload",
                     {{"field", "series_uid"}});
  const std::vector<std::string>& files = found->second;
  auto name_of = [](const std::string& f) { return fs::path(f).filename().string(); };
  // An Enhanced CT is one multi-frame file whose positions live in functional groups: say so
  // before asking it for a per-slice position it does not have.
  for (const auto& f : files) {
    const auto frames = numbers(s.scanner.GetValue(f.c_str(), kFrames), 1);
    if (!frames.empty() && frames[0] > 1)
      throw DicomError("unsupported_dicom",
                       "'" + name_of(f) + "' is multi-frame (" + std::to_string(int(frames[0])) +
                           " frames, an Enhanced CT): not read yet; export the series as "
                           "single-frame slices");
  }

  // One orientation for the whole series; rows along r, columns along c, slices along r × c.
  const std::vector<double> iop = numbers(s.scanner.GetValue(files[0].c_str(), kOrientation), 6);
  if (iop.empty())
    throw DicomError("inconsistent_series",
                     "slice '" + name_of(files[0]) + "' has no valid Image Orientation (Patient)");
  const Eigen::Vector3d r(iop[0], iop[1], iop[2]), c(iop[3], iop[4], iop[5]);
  if (std::abs(r.norm() - 1) > 1e-3 || std::abs(c.norm() - 1) > 1e-3 || std::abs(r.dot(c)) > 1e-3)
    throw DicomError("inconsistent_series",
                     "the Image Orientation (Patient) is not two orthonormal directions");
  const Eigen::Vector3d n = r.normalized().cross(c.normalized());
  std::vector<Slice> slices;
  for (const auto& f : files) {
    const auto o = numbers(s.scanner.GetValue(f.c_str(), kOrientation), 6);
    if (o.empty() || (Eigen::Map<const Eigen::Matrix<double, 6, 1>>(o.data()) -
                      Eigen::Map<const Eigen::Matrix<double, 6, 1>>(iop.data()))
                             .cwiseAbs()
                             .maxCoeff() > 1e-4)
      throw DicomError("inconsistent_series",
                       "slice '" + name_of(f) + "' is oriented differently from the series' first");
    const auto p = numbers(s.scanner.GetValue(f.c_str(), kPosition), 3);
    if (p.empty())
      throw DicomError("inconsistent_series",
                       "slice '" + name_of(f) + "' has no valid Image Position (Patient)");
    Slice sl{f, {p[0], p[1], p[2]}, 0};
    sl.along_normal = sl.position.dot(n);
    slices.push_back(sl);
  }
  if (slices.size() < 2)
    throw DicomError("inconsistent_series", "the series has one slice: a volume needs two or more");
  std::sort(slices.begin(), slices.end(),
            [](const Slice& a, const Slice& b) { return a.along_normal < b.along_normal; });
  const double span = slices.back().along_normal - slices.front().along_normal;
  const double spacing_z = span / static_cast<double>(slices.size() - 1);
  for (size_t k = 0; k + 1 < slices.size(); ++k) {
    const double step = slices[k + 1].along_normal - slices[k].along_normal;
    if (step < 1e-3)
      throw DicomError("inconsistent_series", "slices '" + name_of(slices[k].file) + "' and '" +
                                                  name_of(slices[k + 1].file) +
                                                  "' lie at the same position");
    if (std::abs(step - spacing_z) > std::max(0.05, 0.01 * spacing_z))
      throw DicomError("inconsistent_series", "the slices are not evenly spaced (" +
                                                  std::to_string(step) + " mm after '" +
                                                  name_of(slices[k].file) + "', " +
                                                  std::to_string(spacing_z) + " mm on average)");
  }
  // A tilted gantry puts each slice's origin sideways of the previous one's normal: the volume
  // is sheared, and reading it as a box would move the bone.
  // Every slice against the first (a single shifted slice is a tilt too).
  Eigen::Vector3d run = Eigen::Vector3d::Zero(), sideways = Eigen::Vector3d::Zero();
  for (const Slice& sl : slices) {
    const Eigen::Vector3d r_k = sl.position - slices.front().position;
    const Eigen::Vector3d side_k = r_k - r_k.dot(n) * n;
    if (side_k.norm() - 0.01 * r_k.norm() > sideways.norm() - 0.01 * run.norm()) {
      run = r_k;
      sideways = side_k;
    }
  }
  if (sideways.norm() > 0.01 * run.norm() + 0.01) {
    const double tilt_deg = std::atan2(sideways.norm(), std::abs(run.dot(n))) * 180 / M_PI;
    throw DicomError("gantry_tilt",
                     "the series was acquired with a tilted gantry (" + std::to_string(tilt_deg) +
                         "° between the slice stack and its normal): resample it to an orthogonal "
                         "volume first",
                     {{"tilt_deg", tilt_deg}});
  }
  const auto ps = numbers(s.scanner.GetValue(slices[0].file.c_str(), kPixelSpacing), 2);
  if (ps.empty() || !(ps[0] > 0) || !(ps[1] > 0))
    throw DicomError("inconsistent_series",
                     "slice '" + name_of(slices[0].file) + "' has no valid Pixel Spacing");
  for (const Slice& sl : slices) {
    const auto p = numbers(s.scanner.GetValue(sl.file.c_str(), kPixelSpacing), 2);
    if (p.empty() || std::abs(p[0] - ps[0]) > 1e-4 || std::abs(p[1] - ps[1]) > 1e-4)
      throw DicomError("inconsistent_series", "slice '" + name_of(sl.file) +
                                                  "' has a Pixel Spacing other than the first's");
  }

  gdcm::ImageReader first;
  first.SetFileName(slices[0].file.c_str());
  if (!first.Read())
    throw DicomError("unsupported_dicom",
                     "slice '" + name_of(slices[0].file) + "' has no readable image");
  const unsigned cols = first.GetImage().GetDimension(0), rows = first.GetImage().GetDimension(1);
  const int64_t voxels = int64_t{cols} * rows * static_cast<int64_t>(slices.size());
  if (cols < 2 || rows < 2 || voxels > kMaxVoxels)
    throw DicomError("too_large", "the series is " + std::to_string(cols) + "×" +
                                      std::to_string(rows) + "×" + std::to_string(slices.size()) +
                                      " voxels; the limit is 512³ and at least 2 a side");
  ScalarVolume v;
  v.dims = {static_cast<int>(cols), static_cast<int>(rows), static_cast<int>(slices.size())};
  v.origin_mm = slices[0].position;
  // Pixel Spacing is (between rows, between columns): x (along a row) is its second value.
  v.spacing_mm = {ps[1], ps[0], spacing_z};
  v.direction.col(0) = r.normalized();
  v.direction.col(1) = c.normalized();
  v.direction.col(2) = n;
  v.values.resize(static_cast<size_t>(voxels));
  for (size_t k = 0; k < slices.size(); ++k)
    read_slice(slices[k], cols, rows, v.values.data() + k * size_t{cols} * rows);
  if (identity) {
    const char* f = slices[0].file.c_str();
    identity->patient_id = trimmed(s.scanner.GetValue(f, kPatientId));
    identity->patient_name = trimmed(s.scanner.GetValue(f, kPatientName));
    identity->study_uid = trimmed(s.scanner.GetValue(f, kStudyUid));
    identity->series_uid = found->first;
    identity->study_date = trimmed(s.scanner.GetValue(f, kStudyDate));
    identity->modality = trimmed(s.scanner.GetValue(f, kModality));
  }
  return v;
}

}  // namespace cranio::geometry
