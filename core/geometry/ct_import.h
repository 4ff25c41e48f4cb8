// CT volumes to a bone surface: VTK's readers (MetaImage .mha, NIfTI .nii/.nii.gz, a DICOM
// series folder) and flying edges at a Hounsfield threshold.
#pragma once

#include <filesystem>
#include <string>

#include "geometry/mesh_io.h"
#include "geometry/triangle_mesh.h"

namespace cranio::geometry {

enum class VolumeFormat { kMetaImage, kNifti, kNiftiGz, kDicomFolder };

struct VolumeInfo {
  int dims[3] = {0, 0, 0};
  double spacing_mm[3] = {0, 0, 0};
  double min_value = 0, max_value = 0;
};

// Reads the volume at `path` (a file, or for DICOM a folder) and extracts the isosurface at
// `iso_value` (HU for CT). Coordinates: the volume's origin and spacing, in mm. Throws
// MeshIoError naming what is wrong (unreadable, empty, no voxel above the threshold).
TriangleMesh ct_isosurface(const std::filesystem::path& path, VolumeFormat format, double iso_value,
                           VolumeInfo* info);

}  // namespace cranio::geometry
