// Model uploads: STL, OBJ, PLY meshes, MHA/NIfTI volumes and DICOM or .mhd zips, as the
// server's import takes them. The first byte picks the name the client sent (or none, so
// the format is sniffed). Refusals (ImportError) are the expected outcome of most inputs.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "geometry/model_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const char* kNames[] = {"m.stl", "m.obj",    "m.ply", "v.mha",
                                 "v.nii", "v.nii.gz", "s.zip", ""};
  const char* name = kNames[data[0] % 8];
  const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    cranio::geometry::import_model(bytes, name, "", cranio::geometry::ImportOptions{});
  } catch (const cranio::geometry::ImportError&) {
  }
  return 0;
}
