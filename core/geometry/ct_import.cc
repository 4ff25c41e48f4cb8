#include "geometry/ct_import.h"

#include "geometry/dicom_series.h"
#include "util/format.h"

#include <Eigen/LU>
#include <algorithm>

#include <vtkCellArray.h>
#include <vtkDataArray.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkImageReader2.h>
#include <vtkInformation.h>
#include <vtkMatrix4x4.h>
#include <vtkMetaImageReader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <fstream>
#include <locale>
#include <sstream>
#include <vector>

namespace cranio::geometry {

namespace {

// 512³: a head CT at 0.5 mm is 512×512×≤ 500. Above this the reader alone would take > 256 MiB
// at 2 bytes a voxel, and our float copy twice that.
constexpr int64_t kMaxVolumeVoxels = int64_t{512} * 512 * 512;

// VTK's MetaIO never returned on "NDims = -2" (fuzz_model_import, a 30 s timeout). Its
// header's NDims and DimSize are checked first: NDims 2 to 4, and as many positive sizes. Returns
// the direction from TransformMatrix (synonyms Rotation, Orientation), which VTK 9.1's reader
// drops: MetaIO lists it axis by axis, the first three numbers the direction of the first axis.
Eigen::Matrix3d check_metaimage_header(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(64 * 1024, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  std::istringstream lines(head);
  std::string line;
  long ndims = -1;
  std::vector<std::string> sizes;
  std::vector<double> transform;
  while (std::getline(lines, line)) {
    const size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::istringstream key_in(line.substr(0, eq)), value_in(line.substr(eq + 1));
    std::string key;
    key_in >> key;
    if (key == "NDims") {
      std::string v;
      value_in >> v;
      if (v.empty() || v.size() > 2 || v.find_first_not_of("0123456789") != std::string::npos)
        throw MeshIoError("the MetaImage header's NDims '" + v.substr(0, 12) +
                          "' is not 2, 3 or 4");
      ndims = std::stol(v);
      if (ndims < 2 || ndims > 4)
        throw MeshIoError("the MetaImage header's NDims " + v + " is not 2, 3 or 4");
    } else if (key == "DimSize") {
      for (std::string v; value_in >> v;) sizes.push_back(v);
    } else if (key == "TransformMatrix" || key == "Rotation" || key == "Orientation") {
      value_in.imbue(std::locale::classic());
      for (double v; value_in >> v;) transform.push_back(v);
      if (!value_in.eof()) transform.clear();  // stopped before the end: not all numbers
    }
    if (key == "ElementDataFile") break;  // the header ends here
  }
  if (ndims < 0) return Eigen::Matrix3d::Identity();  // no NDims: VTK refuses the file itself
  if (sizes.size() != static_cast<size_t>(ndims))
    throw MeshIoError("the MetaImage header's DimSize gives " + std::to_string(sizes.size()) +
                      " sizes for NDims " + std::to_string(ndims));
  for (const auto& v : sizes)
    if (v.empty() || v.size() > 6 || v.find_first_not_of("0123456789") != std::string::npos ||
        v == "0")
      throw MeshIoError("the MetaImage header's DimSize '" + v.substr(0, 12) +
                        "' is not a positive size");
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
  if (transform.empty()) return direction;
  if (ndims != 3 || transform.size() != 9)
    throw MeshIoError("the MetaImage header's TransformMatrix has " +
                      std::to_string(transform.size()) + " numbers; a 3-D volume needs 9");
  for (int axis = 0; axis < 3; ++axis)
    for (int k = 0; k < 3; ++k) direction(k, axis) = transform[static_cast<size_t>(axis * 3 + k)];
  // Direction cosines: each axis a unit vector, the three orthogonal (a shear is no scanner's).
  if (!direction.allFinite() ||
      (direction.transpose() * direction - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
          1e-3)
    throw MeshIoError(
        "the MetaImage header's TransformMatrix is not a rotation (its axes must be "
        "orthonormal)");
  return direction;
}

// A volume's voxels as VTK's image (origin and spacing; VTK 9.1 has no direction) with the
// direction beside it: voxel (i, j, k) is at origin + direction · (i·sx, j·sy, k·sz).
struct Image {
  vtkSmartPointer<vtkImageData> image;
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
  // Where the image's VTK origin is in the patient frame (differs only for NIfTI, whose VTK
  // origin is not its world position).
  Eigen::Vector3d origin_patient = Eigen::Vector3d::Zero();
  double slope = 1, intercept = 0;  // stored value → HU (NIfTI's scl_slope / scl_inter)
};

// NIfTI's world frame is RAS; the patient frame is LPS. The reader's sform (when its rotation
// part is orthonormal: pixdim is factored out) or else qform maps VTK's data coordinates into
// RAS (docs of vtkNIFTIImageReader, slices already reordered for qfac −1); neither: the file
// has no orientation (NIfTI's "method 1"), and the (origin, spacing) frame stays.
void nifti_frame(vtkNIFTIImageReader* reader, const double vtk_origin[3], Image* out) {
  auto orthonormal = [](const Eigen::Matrix3d& r) {
    return r.allFinite() &&
           (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-3;
  };
  auto read = [](vtkMatrix4x4* m, Eigen::Matrix3d* r, Eigen::Vector3d* t) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) (*r)(i, j) = m->GetElement(i, j);
      (*t)[i] = m->GetElement(i, 3);
    }
  };
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  bool found = false;
  if (vtkMatrix4x4* s = reader->GetSFormMatrix()) {
    read(s, &r, &t);
    found = orthonormal(r);
  }
  if (!found)
    if (vtkMatrix4x4* q = reader->GetQFormMatrix()) {
      read(q, &r, &t);
      found = orthonormal(r);
    }
  if (found && t.allFinite()) {
    const Eigen::Matrix3d ras_to_lps = Eigen::Vector3d(-1, -1, 1).asDiagonal();
    out->direction = ras_to_lps * r;
    out->origin_patient =
        ras_to_lps * (r * Eigen::Vector3d(vtk_origin[0], vtk_origin[1], vtk_origin[2]) + t);
  }
  if (reader->GetRescaleSlope() != 0 && std::isfinite(reader->GetRescaleSlope()) &&
      std::isfinite(reader->GetRescaleIntercept())) {  // scl_slope 0: no scaling (NIfTI-1)
    out->slope = reader->GetRescaleSlope();
    out->intercept = reader->GetRescaleIntercept();
  }
}

vtkSmartPointer<vtkImageData> to_vtk(const ScalarVolume& v) {
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(v.dims[0], v.dims[1], v.dims[2]);
  image->SetOrigin(v.origin_mm.x(), v.origin_mm.y(), v.origin_mm.z());
  image->SetSpacing(v.spacing_mm.x(), v.spacing_mm.y(), v.spacing_mm.z());
  auto scalars = vtkSmartPointer<vtkFloatArray>::New();
  scalars->SetNumberOfValues(static_cast<vtkIdType>(v.values.size()));
  std::copy(v.values.begin(), v.values.end(), scalars->GetPointer(0));
  image->GetPointData()->SetScalars(scalars);
  return image;
}

// The reader for `format`, run: the image, or MeshIoError.
Image read_image(const std::filesystem::path& path, VolumeFormat format,
                 const std::string& series_uid, DicomIdentity* identity = nullptr) {
  if (format == VolumeFormat::kDicomFolder) {
    const ScalarVolume v = read_dicom_series(path, series_uid, identity);
    Image out{to_vtk(v), v.direction, v.origin_mm};
    return out;
  }
  vtkSmartPointer<vtkImageReader2> reader;
  if (format == VolumeFormat::kMetaImage)
    reader = vtkSmartPointer<vtkMetaImageReader>::New();
  else
    reader = vtkSmartPointer<vtkNIFTIImageReader>::New();
  Image out;
  if (format == VolumeFormat::kMetaImage) out.direction = check_metaimage_header(path);
  if (!reader->CanReadFile(path.c_str()))
    throw MeshIoError("the volume file is not readable as " +
                      std::string(format == VolumeFormat::kMetaImage ? "MetaImage" : "NIfTI"));
  reader->SetFileName(path.c_str());
  // The header alone says how much the volume will take: refuse before any voxel is read.
  reader->UpdateInformation();
  int extent[6] = {0, -1, 0, -1, 0, -1};
  if (vtkInformation* info = reader->GetOutputInformation(0);
      info && info->Has(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT()))
    info->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  const int64_t nx = int64_t{extent[1]} - extent[0] + 1, ny = int64_t{extent[3]} - extent[2] + 1,
                nz = int64_t{extent[5]} - extent[4] + 1;
  if (nx > 0 && ny > 0 && nz > 0) {
    const int64_t voxels = nx * ny * nz;
    const int components = std::max(1, reader->GetNumberOfScalarComponents());
    if (voxels > kMaxVolumeVoxels || components > 4)
      throw MeshIoError("the volume declares " + std::to_string(nx) + "×" + std::to_string(ny) +
                        "×" + std::to_string(nz) + " voxels × " + std::to_string(components) +
                        " components; the limit is " + std::to_string(kMaxVolumeVoxels) +
                        " voxels of one component");
  }
  reader->Update();
  vtkSmartPointer<vtkImageData> image = reader->GetOutput();
  if (image == nullptr || image->GetNumberOfPoints() == 0 ||
      image->GetPointData()->GetScalars() == nullptr)
    throw MeshIoError("the volume holds no voxels (unreadable or empty)");
  int dims[3];
  image->GetDimensions(dims);
  if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
    throw MeshIoError("the volume must be at least 2 voxels in each direction");
  out.image = image;
  double o[3];
  image->GetOrigin(o);
  out.origin_patient = {o[0], o[1], o[2]};
  if (format == VolumeFormat::kNifti || format == VolumeFormat::kNiftiGz)
    nifti_frame(vtkNIFTIImageReader::SafeDownCast(reader), o, &out);
  return out;
}

}  // namespace

ScalarVolume read_volume(const std::filesystem::path& path, VolumeFormat format,
                         const std::string& series_uid) {
  if (format == VolumeFormat::kDicomFolder) return read_dicom_series(path, series_uid);
  const Image read = read_image(path, format, series_uid);
  const vtkSmartPointer<vtkImageData>& image = read.image;
  ScalarVolume v;
  v.direction = read.direction;
  image->GetDimensions(v.dims.data());
  double spacing[3];
  image->GetSpacing(spacing);
  v.origin_mm = read.origin_patient;
  v.spacing_mm = {spacing[0], spacing[1], spacing[2]};
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  v.values.resize(static_cast<size_t>(scalars->GetNumberOfTuples()));
  for (vtkIdType i = 0; i < scalars->GetNumberOfTuples(); ++i)
    v.values[static_cast<size_t>(i)] =
        static_cast<float>(read.slope * scalars->GetComponent(i, 0) + read.intercept);
  return v;
}

TriangleMesh ct_isosurface(const std::filesystem::path& path, VolumeFormat format, double iso_value,
                           VolumeInfo* info, const std::string& series_uid) {
  const Image read = read_image(path, format, series_uid, info ? &info->dicom : nullptr);
  const vtkSmartPointer<vtkImageData>& image = read.image;
  int dims[3];
  image->GetDimensions(dims);
  double raw_range[2];
  image->GetScalarRange(raw_range);
  // The threshold is in HU; the image holds stored values (NIfTI's scl_slope / scl_inter).
  const double range[2] = {
      std::min(read.slope * raw_range[0], read.slope * raw_range[1]) + read.intercept,
      std::max(read.slope * raw_range[0], read.slope * raw_range[1]) + read.intercept};
  if (info) {
    double spacing[3];
    image->GetSpacing(spacing);
    for (int k = 0; k < 3; ++k) {
      info->dims[k] = dims[k];
      info->spacing_mm[k] = spacing[k];
    }
    info->min_value = range[0];
    info->max_value = range[1];
    info->origin_mm = read.origin_patient;
    info->direction = read.direction;
  }
  if (iso_value >= range[1] || iso_value <= range[0])
    throw MeshIoError("threshold " + fmt_number(iso_value) + " is outside the volume's range [" +
                      fmt_number(range[0]) + ", " + fmt_number(range[1]) +
                      "]: no bone surface (give iso_hu)");
  vtkNew<vtkFlyingEdges3D> surface;
  surface->SetInputData(image);
  surface->SetValue(0, (iso_value - read.intercept) / read.slope);
  surface->ComputeNormalsOff();
  surface->ComputeGradientsOff();
  surface->ComputeScalarsOff();
  surface->Update();
  vtkPolyData* poly = surface->GetOutput();
  TriangleMesh mesh;
  vtkPoints* points = poly->GetPoints();
  if (points == nullptr || poly->GetNumberOfPolys() == 0)
    throw MeshIoError("no isosurface at threshold " + fmt_number(iso_value));
  // Flying edges places a vertex at origin + index·spacing; in the patient frame it is at
  // origin_patient + direction · index·spacing.
  double o[3];
  image->GetOrigin(o);
  const Eigen::Vector3d origin(o[0], o[1], o[2]);
  const bool turned = !read.direction.isIdentity(0) || read.origin_patient != origin;
  mesh.vertices_mm.resize(static_cast<size_t>(points->GetNumberOfPoints()));
  for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i) {
    double p[3];
    points->GetPoint(i, p);
    const Eigen::Vector3d q(p[0], p[1], p[2]);
    mesh.vertices_mm[static_cast<size_t>(i)] =
        turned ? Eigen::Vector3d(read.origin_patient + read.direction * (q - origin)) : q;
  }
  vtkCellArray* polys = poly->GetPolys();
  polys->InitTraversal();
  vtkIdType n = 0;
  const vtkIdType* ids = nullptr;
  // A mirroring direction (det −1, e.g. a left-handed MetaImage) turns the triangles inside out.
  const bool mirrored = read.direction.determinant() < 0;
  while (polys->GetNextCell(n, ids))
    if (n == 3)
      mesh.triangles.push_back({static_cast<uint32_t>(ids[0]),
                                static_cast<uint32_t>(mirrored ? ids[2] : ids[1]),
                                static_cast<uint32_t>(mirrored ? ids[1] : ids[2])});
  return mesh;
}

}  // namespace cranio::geometry
