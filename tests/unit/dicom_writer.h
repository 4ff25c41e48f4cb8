// Writes a CT series as a scanner would (one CT Image Storage file per slice, GDCM), for the
// tests of the DICOM reader and of DICOM uploads: any orientation, slice order, gantry tilt,
// shuffled file names, unsigned values with intercept −1024. The HU of each voxel comes from
// a callback given the slice index and the voxel's patient position.
#pragma once

#include <gdcmAttribute.h>
#include <gdcmImage.h>
#include <gdcmImageWriter.h>
#include <gdcmUIDs.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace cranio::testing {

struct SeriesGeometry {
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns: row dir, column dir, normal
  double sx = 0.9, sy = 0.7, sz = 1.2;                 // along a row, down a column, slices
  int cols = 80, rows = 100, slices = 56;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();  // Image Position (Patient) of slice 0
  double tilt_mm_per_slice = 0;  // each IPP sideways along the row direction (a gantry tilt)
  bool descending = false;       // slice k at first − k·sz·n (file order against the normal)
  std::string series_uid = "1.2.826.0.1.3680043.9.7307.1.1";

  Eigen::Vector3d slice_position(int k) const {
    return first + (descending ? -1.0 : 1.0) * k * sz * axes.col(2) +
           k * tilt_mm_per_slice * axes.col(0);
  }
  Eigen::Vector3d position(int i, int j, int k) const {
    return slice_position(k) + i * sx * axes.col(0) + j * sy * axes.col(1);
  }
};

// hu(i, j, k, patient position) for each voxel; values are stored as HU + 1024 (0..65535).
using HuAt = std::function<double(int, int, int, const Eigen::Vector3d&)>;

inline void write_dicom_series(const std::filesystem::path& dir, const SeriesGeometry& g,
                               const std::string& prefix, uint64_t shuffle_seed, const HuAt& hu) {
  std::filesystem::create_directories(dir);
  std::vector<int> names(static_cast<size_t>(g.slices));
  for (int k = 0; k < g.slices; ++k) names[static_cast<size_t>(k)] = k;
  std::mt19937_64 rng(shuffle_seed);
  std::shuffle(names.begin(), names.end(), rng);  // file names say nothing of the order
  const Eigen::Vector3d r = g.axes.col(0), c = g.axes.col(1);
  for (int k = 0; k < g.slices; ++k) {
    const Eigen::Vector3d ipp = g.slice_position(k);
    std::vector<uint16_t> pixels(static_cast<size_t>(g.cols * g.rows));
    for (int j = 0; j < g.rows; ++j)
      for (int i = 0; i < g.cols; ++i)
        pixels[static_cast<size_t>(j * g.cols + i)] = static_cast<uint16_t>(
            std::clamp(hu(i, j, k, g.position(i, j, k)) + 1024, 0.0, 65535.0));
    gdcm::ImageWriter w;
    gdcm::Image& im = w.GetImage();
    im.SetNumberOfDimensions(2);
    im.SetDimension(0, static_cast<unsigned>(g.cols));
    im.SetDimension(1, static_cast<unsigned>(g.rows));
    im.SetPixelFormat(gdcm::PixelFormat::UINT16);
    im.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
    const double cosines[6] = {r.x(), r.y(), r.z(), c.x(), c.y(), c.z()};
    // One coordinate at a time: the array form copies only as many as the image has dimensions
    // (a 2-D slice's z became 0); with three GDCM writes an Enhanced CT instead.
    for (unsigned a = 0; a < 3; ++a) im.SetOrigin(a, ipp[a]);
    im.SetDirectionCosines(cosines);
    im.SetSpacing(0, g.sx);
    im.SetSpacing(1, g.sy);
    im.SetSpacing(2, g.sz);
    im.SetIntercept(-1024);  // unsigned stored values, as many scanners write them
    im.SetSlope(1);
    gdcm::DataElement pixel_data(gdcm::Tag(0x7fe0, 0x0010));
    pixel_data.SetByteValue(reinterpret_cast<const char*>(pixels.data()),
                            static_cast<uint32_t>(pixels.size() * sizeof(uint16_t)));
    im.SetDataElement(pixel_data);
    gdcm::DataSet& ds = w.GetFile().GetDataSet();
    const char* ct = gdcm::UIDs::GetUIDString(gdcm::UIDs::CTImageStorage);
    gdcm::DataElement sop_class(gdcm::Tag(0x0008, 0x0016));
    sop_class.SetVR(gdcm::VR::UI);
    sop_class.SetByteValue(ct, static_cast<uint32_t>(std::strlen(ct)));
    ds.Replace(sop_class);
    gdcm::Attribute<0x0020, 0x000e> series{g.series_uid};
    ds.Replace(series.GetAsDataElement());
    gdcm::Attribute<0x0008, 0x0060> modality{"CT"};
    ds.Replace(modality.GetAsDataElement());
    gdcm::Attribute<0x0010, 0x0020> patient{"CRANIO-TEST-7"};
    ds.Replace(patient.GetAsDataElement());
    const auto file = dir / (prefix + std::to_string(names[static_cast<size_t>(k)]) + ".dcm");
    w.SetFileName(file.c_str());
    if (!w.Write()) throw std::runtime_error("cannot write " + file.string());
  }
}

}  // namespace cranio::testing
