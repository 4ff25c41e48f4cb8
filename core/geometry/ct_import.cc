#include "geometry/ct_import.h"

#include "util/format.h"

#include <algorithm>

#include <vtkCellArray.h>
#include <vtkDICOMImageReader.h>
#include <vtkDataArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkImageReader2.h>
#include <vtkInformation.h>
#include <vtkMetaImageReader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <fstream>
#include <sstream>
#include <vector>

namespace cranio::geometry {

namespace {

// 512³: a head CT at 0.5 mm is 512×512×≤ 500. Above this the reader alone would take > 256 MiB
// at 2 bytes a voxel, and our float copy twice that.
constexpr int64_t kMaxVolumeVoxels = int64_t{512} * 512 * 512;

// VTK's MetaIO never returned on "NDims = -2" (fuzz_model_import, a 30 s timeout). Its
// header's NDims and DimSize are checked first: NDims 2 to 4, and as many positive sizes.
void check_metaimage_header(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(64 * 1024, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  std::istringstream lines(head);
  std::string line;
  long ndims = -1;
  std::vector<std::string> sizes;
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
    }
    if (key == "ElementDataFile") break;  // the header ends here
  }
  if (ndims < 0) return;  // no NDims: VTK refuses the file itself
  if (sizes.size() != static_cast<size_t>(ndims))
    throw MeshIoError("the MetaImage header's DimSize gives " + std::to_string(sizes.size()) +
                      " sizes for NDims " + std::to_string(ndims));
  for (const auto& v : sizes)
    if (v.empty() || v.size() > 6 || v.find_first_not_of("0123456789") != std::string::npos ||
        v == "0")
      throw MeshIoError("the MetaImage header's DimSize '" + v.substr(0, 12) +
                        "' is not a positive size");
}

// The reader for `format`, run: the image, or MeshIoError.
vtkSmartPointer<vtkImageData> read_image(const std::filesystem::path& path, VolumeFormat format) {
  vtkSmartPointer<vtkImageReader2> reader;
  switch (format) {
    case VolumeFormat::kMetaImage:
      reader = vtkSmartPointer<vtkMetaImageReader>::New();
      break;
    case VolumeFormat::kNifti:
    case VolumeFormat::kNiftiGz:
      reader = vtkSmartPointer<vtkNIFTIImageReader>::New();
      break;
    case VolumeFormat::kDicomFolder: {
      auto dicom = vtkSmartPointer<vtkDICOMImageReader>::New();
      dicom->SetDirectoryName(path.c_str());
      reader = dicom;
      break;
    }
  }
  if (format == VolumeFormat::kMetaImage) check_metaimage_header(path);
  if (format != VolumeFormat::kDicomFolder) {
    if (!reader->CanReadFile(path.c_str()))
      throw MeshIoError("the volume file is not readable as " +
                        std::string(format == VolumeFormat::kMetaImage ? "MetaImage" : "NIfTI"));
    reader->SetFileName(path.c_str());
  }
  // The header alone says how much the volume will take: refuse before any voxel is read.
  reader->UpdateInformation();
  int extent[6] = {0, -1, 0, -1, 0, -1};
  if (vtkInformation* out = reader->GetOutputInformation(0);
      out && out->Has(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT()))
    out->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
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
  return image;
}

}  // namespace

ScalarVolume read_volume(const std::filesystem::path& path, VolumeFormat format) {
  const vtkSmartPointer<vtkImageData> image = read_image(path, format);
  ScalarVolume v;
  image->GetDimensions(v.dims.data());
  double origin[3], spacing[3];
  image->GetOrigin(origin);
  image->GetSpacing(spacing);
  v.origin_mm = {origin[0], origin[1], origin[2]};
  v.spacing_mm = {spacing[0], spacing[1], spacing[2]};
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  v.values.resize(static_cast<size_t>(scalars->GetNumberOfTuples()));
  for (vtkIdType i = 0; i < scalars->GetNumberOfTuples(); ++i)
    v.values[static_cast<size_t>(i)] = static_cast<float>(scalars->GetComponent(i, 0));
  return v;
}

TriangleMesh ct_isosurface(const std::filesystem::path& path, VolumeFormat format, double iso_value,
                           VolumeInfo* info) {
  const vtkSmartPointer<vtkImageData> image = read_image(path, format);
  int dims[3];
  image->GetDimensions(dims);
  double range[2];
  image->GetScalarRange(range);
  if (info) {
    double spacing[3];
    image->GetSpacing(spacing);
    for (int k = 0; k < 3; ++k) {
      info->dims[k] = dims[k];
      info->spacing_mm[k] = spacing[k];
    }
    info->min_value = range[0];
    info->max_value = range[1];
  }
  if (iso_value >= range[1] || iso_value <= range[0])
    throw MeshIoError("threshold " + fmt_number(iso_value) + " is outside the volume's range [" +
                      fmt_number(range[0]) + ", " + fmt_number(range[1]) +
                      "]: no bone surface (give iso_hu)");
  vtkNew<vtkFlyingEdges3D> surface;
  surface->SetInputData(image);
  surface->SetValue(0, iso_value);
  surface->ComputeNormalsOff();
  surface->ComputeGradientsOff();
  surface->ComputeScalarsOff();
  surface->Update();
  vtkPolyData* poly = surface->GetOutput();
  TriangleMesh mesh;
  vtkPoints* points = poly->GetPoints();
  if (points == nullptr || poly->GetNumberOfPolys() == 0)
    throw MeshIoError("no isosurface at threshold " + fmt_number(iso_value));
  mesh.vertices_mm.resize(static_cast<size_t>(points->GetNumberOfPoints()));
  for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i) {
    double p[3];
    points->GetPoint(i, p);
    mesh.vertices_mm[static_cast<size_t>(i)] = {p[0], p[1], p[2]};
  }
  vtkCellArray* polys = poly->GetPolys();
  polys->InitTraversal();
  vtkIdType n = 0;
  const vtkIdType* ids = nullptr;
  while (polys->GetNextCell(n, ids))
    if (n == 3)
      mesh.triangles.push_back({static_cast<uint32_t>(ids[0]), static_cast<uint32_t>(ids[1]),
                                static_cast<uint32_t>(ids[2])});
  return mesh;
}

}  // namespace cranio::geometry
