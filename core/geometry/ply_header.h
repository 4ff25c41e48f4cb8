// The header of a PLY file (Turk's format, as Paul Bourke documents it), checked against its
// grammar before assimp (meshes) or PCL (clouds) reads the file: both libraries trust the
// header, and fuzzing found each of them aborting, hanging or corrupting its heap on headers
// that are not PLY (fuzz/contained, fuzz/regressions).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace cranio::geometry {

class PlyHeaderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PlyProperty {
  std::string name;
  std::string type;        // char … double (or int8 … float64)
  std::string count_type;  // a list's count type; empty for a scalar
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  std::string format;  // ascii, binary_little_endian or binary_big_endian
  std::vector<PlyElement> elements;
  size_t body_offset = 0;  // the first byte after the end_header line
  // The fewest bytes the body can take: binary, each property's size (a list's count);
  // ASCII, two characters a property.
  double min_body_bytes() const;
  const PlyElement* element(std::string_view name) const;
};

inline constexpr uint64_t kWholeFile = ~uint64_t{0};

// Bytes one value of a PLY type takes in a binary file; 0 if `type` is not a PLY type.
int ply_type_bytes(std::string_view type);

// Parses and checks the header in `bytes` (a whole file or at least its header): the magic
// line, one format line, comment / obj_info lines, elements with decimal counts, properties
// of known types after an element, end_header on its own line, printable ASCII throughout,
// at most 64 KiB; and that the declared counts fit the bytes after it (`file_bytes`: the
// whole file's size when `bytes` is only its start). Throws PlyHeaderError naming what is
// wrong.
PlyHeader parse_ply_header(std::string_view bytes, uint64_t file_bytes = kWholeFile);

}  // namespace cranio::geometry
