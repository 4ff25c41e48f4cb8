#include "geometry/ply_header.h"

#include <algorithm>
#include <sstream>

namespace cranio::geometry {
namespace {

constexpr size_t kMaxHeaderBytes = 64 * 1024;

[[noreturn]] void refuse(const std::string& why, int line) {
  throw PlyHeaderError("the PLY header is malformed: " + why + " (line " + std::to_string(line) +
                       ")");
}

std::vector<std::string> words_of(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> w;
  for (std::string s; in >> s;) w.push_back(s);
  return w;
}

bool is_count(const std::string& s) {
  return !s.empty() && s.size() <= 12 && s.find_first_not_of("0123456789") == std::string::npos;
}

}  // namespace

int ply_type_bytes(std::string_view type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "float" || type == "int32" || type == "uint32" ||
      type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

double PlyHeader::min_body_bytes() const {
  const bool ascii = format == "ascii";
  double need = 0;
  for (const auto& e : elements) {
    double per_element = 0;
    for (const auto& p : e.properties)
      per_element += ascii ? 2 : ply_type_bytes(p.count_type.empty() ? p.type : p.count_type);
    need += static_cast<double>(e.count) * per_element;
  }
  return need;
}

const PlyElement* PlyHeader::element(std::string_view name) const {
  for (const auto& e : elements)
    if (e.name == name) return &e;
  return nullptr;
}

PlyHeader parse_ply_header(std::string_view bytes, uint64_t file_bytes) {
  if (file_bytes == kWholeFile) file_bytes = bytes.size();
  if (bytes.substr(0, 4) != "ply\n" && bytes.substr(0, 5) != "ply\r\n")
    refuse("the first line is not 'ply'", 1);
  const size_t end = bytes.substr(0, kMaxHeaderBytes).find("end_header");
  if (end == std::string_view::npos)
    throw PlyHeaderError("the PLY header has no end_header within its first 64 KiB");
  for (const char c : bytes.substr(0, end))
    if (!(c == '\n' || c == '\r' || c == '\t' || (c >= 0x20 && c < 0x7f)))
      throw PlyHeaderError("the PLY header holds a byte that is not printable ASCII");
  PlyHeader h;
  std::istringstream lines{std::string(bytes.substr(0, end))};
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto w = words_of(line);
    if (number == 1) {
      if (line != "ply") refuse("the first line is not 'ply'", number);
      continue;
    }
    if (w.empty()) refuse("an empty line", number);
    const std::string& key = w[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (!h.format.empty()) refuse("a second format line", number);
      if (w.size() != 3 ||
          (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian"))
        refuse("format must be ascii, binary_little_endian or binary_big_endian", number);
      if (w[2] != "1.0") refuse("format version '" + w[2] + "' is not 1.0", number);
      h.format = w[1];
    } else if (key == "element") {
      if (h.format.empty()) refuse("an element before the format line", number);
      if (w.size() != 3 || !is_count(w[2])) refuse("element needs a name and a count", number);
      h.elements.push_back({w[1], std::stoull(w[2]), {}});
    } else if (key == "property") {
      if (h.elements.empty()) refuse("a property before any element", number);
      PlyProperty p;
      if (w.size() == 5 && w[1] == "list") {
        if (ply_type_bytes(w[2]) == 0 || w[2] == "float" || w[2] == "double" || w[2] == "float32" ||
            w[2] == "float64")
          refuse("a list's count type '" + w[2] + "' is not an integer type", number);
        if (ply_type_bytes(w[3]) == 0) refuse("unknown type '" + w[3] + "'", number);
        p = {w[4], w[3], w[2]};
      } else if (w.size() == 3 && ply_type_bytes(w[1]) != 0) {
        p = {w[2], w[1], {}};
      } else {
        refuse("property needs a known type and a name", number);
      }
      auto& props = h.elements.back().properties;
      if (std::any_of(props.begin(), props.end(), [&](const auto& q) { return q.name == p.name; }))
        refuse("property '" + p.name + "' is listed twice", number);
      props.push_back(std::move(p));
    } else {
      refuse("unexpected line '" + line.substr(0, 40) + "'", number);
    }
  }
  if (number == 0) refuse("the first line is not 'ply'", 1);
  // An element of no properties takes no bytes, so its count would escape the size check
  // below while the readers still loop over it.
  for (const auto& e : h.elements)
    if (e.count > 0 && e.properties.empty())
      throw PlyHeaderError("the PLY header's element '" + e.name + "' declares " +
                           std::to_string(e.count) + " items but no properties");
  if (h.format.empty()) throw PlyHeaderError("the PLY header has no format line");
  // end_header on a line of its own, then its line ending.
  if (end == 0 || bytes[end - 1] != '\n')
    throw PlyHeaderError("the PLY header's end_header is not on a line of its own");
  size_t body = end + std::string_view("end_header").size();
  if (body < bytes.size() && bytes[body] == '\r') ++body;
  if (body < bytes.size() && bytes[body] != '\n')
    throw PlyHeaderError("the PLY header's end_header line holds more than end_header");
  h.body_offset = std::min(bytes.size(), body + 1);
  const double have =
      static_cast<double>(std::max<uint64_t>(file_bytes, h.body_offset) - h.body_offset);
  if (h.min_body_bytes() > have)
    throw PlyHeaderError("the PLY header declares elements that need at least " +
                         std::to_string(static_cast<uint64_t>(h.min_body_bytes())) +
                         " bytes; the file has " + std::to_string(static_cast<uint64_t>(have)) +
                         " after its header");
  return h;
}

}  // namespace cranio::geometry
