// CT volumes to a bone surface: VTK's readers (MetaImage .mha, NIfTI .nii/.nii.gz, a DICOM
// series folder) and flying edges at a Hounsfield threshold.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "geometry/mesh_io.h"
#include "geometry/triangle_mesh.h"

namespace cranio::geometry {

enum class VolumeFormat { kMetaImage, kNifti, kNiftiGz, kDicomFolder };

// Who and what a DICOM series is of: protected health information, shown only to roles that
// may see it (docs/security.md).
struct DicomIdentity {
  std::string patient_id, patient_name, study_uid, series_uid, study_date, modality;
};

struct VolumeInfo {
  int dims[3] = {0, 0, 0};
  double spacing_mm[3] = {0, 0, 0};
  double min_value = 0, max_value = 0;
  Eigen::Vector3d origin_mm = Eigen::Vector3d::Zero();
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // the patient frame's axes
  DicomIdentity dicom;                                      // a DICOM series only
};

// A CT volume as the simulator's truth needs it: voxel (i, j, k) sits at
// origin_mm + direction · (i·spacing_x, j·spacing_y, k·spacing_z), model frame, mm.
struct ScalarVolume {
  std::array<int, 3> dims{0, 0, 0};
  Eigen::Vector3d origin_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d spacing_mm = Eigen::Vector3d::Ones();
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
  std::vector<float> values;  // x fastest
};

// Reads the volume at `path` (a file, or for DICOM a folder: GDCM, dicom_series.h) in the
// patient frame (mm): a DICOM series' orientation and a MetaImage's TransformMatrix are its
// direction, and a NIfTI file's sform/qform (RAS turned into LPS) with its rescale applied.
// `series_uid` picks one of several DICOM series. Throws MeshIoError or DicomError.
ScalarVolume read_volume(const std::filesystem::path& path, VolumeFormat format,
                         const std::string& series_uid = "");

// Reads the volume at `path` (as read_volume) and extracts the isosurface at `iso_value` (HU
// for CT), in the same frame as read_volume's voxels. Throws MeshIoError naming what is wrong
// (unreadable, empty, no voxel above the threshold) or DicomError.
TriangleMesh ct_isosurface(const std::filesystem::path& path, VolumeFormat format, double iso_value,
                           VolumeInfo* info, const std::string& series_uid = "");

}  // namespace cranio::geometry
