#include "registration/point_cloud.h"

#include "geometry/ply_header.h"

#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>

namespace cranio::registration {

CloudFormat sniff_format(std::string_view bytes) {
  if (bytes.substr(0, 3) == "ply") return CloudFormat::kPly;
  // A PCD starts with comments or its VERSION / FIELDS header.
  const std::string_view head = bytes.substr(0, 512);
  if (head.find("FIELDS") != std::string_view::npos && head.find("DATA") != std::string_view::npos)
    return CloudFormat::kPcd;
  throw RegistrationError("bad_cloud", "the point cloud is neither PCD nor PLY (no header found)");
}

CloudUnit parse_unit(const std::string& unit) {
  if (unit == "m") return CloudUnit::kMetre;
  if (unit == "mm") return CloudUnit::kMillimetre;
  throw RegistrationError("invalid_parameter", "unit: must be \"m\" or \"mm\"",
                          {{"field", "unit"}});
}

namespace {

// No depth camera sees beyond this; a coordinate past it is a corrupt or hostile file (and
// past ~1e18 it would overflow the voxel grids' integer cell keys).
constexpr double kMaxCoordinateMm = 100'000;

Cloud to_mm(const pcl::PointCloud<pcl::PointXYZ>& in, CloudUnit unit) {
  const double scale = unit == CloudUnit::kMetre ? 1000.0 : 1.0;
  Cloud out;
  out.reserve(in.size());
  for (size_t i = 0; i < in.points.size(); ++i) {
    const auto& p = in.points[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) continue;
    const Eigen::Vector3d q(scale * p.x, scale * p.y, scale * p.z);
    if (!(q.cwiseAbs().maxCoeff() <= kMaxCoordinateMm))
      throw RegistrationError("bad_cloud", "point " + std::to_string(i) + " lies " +
                                               std::to_string(q.norm() / 1000) +
                                               " m away: no depth camera sees beyond 100 m (is "
                                               "the unit right?)");
    out.push_back(q);
  }
  return out;
}

// The point count a PCD or PLY header declares, checked against the file's size before PCL
// allocates for it: a 1 KB file claiming a billion points is refused here.
constexpr uint64_t kMaxCloudPoints = 20'000'000;

void check_declared_points(const std::string& head, uint64_t file_bytes, CloudFormat format) {
  std::istringstream lines(head);
  std::string line;
  uint64_t declared = 0;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string a, b;
    words >> a;
    if (format == CloudFormat::kPcd && a == "POINTS") {
      words >> declared;
    } else if (format == CloudFormat::kPly && a == "element" && (words >> b) && b == "vertex") {
      words >> declared;
    }
    if (a == "DATA" || a == "end_header") break;
  }
  // Every point takes at least 2 bytes even in ASCII ("0\n" per coordinate is more).
  if (declared > kMaxCloudPoints || declared > file_bytes / 2)
    throw RegistrationError(
        "bad_cloud", "the header declares " + std::to_string(declared) + " points; a file of " +
                         std::to_string(file_bytes) + " bytes holds at most " +
                         std::to_string(std::min(file_bytes / 2, kMaxCloudPoints)));
}

// PCL 1.13's PCDReader dereferences null on headers it does not expect ("FIELDSDATA" is
// enough: found by fuzz_point_cloud). Only a header that follows the format's grammar
// reaches it: comments, then KEY value lines in the order VERSION, FIELDS, SIZE, TYPE,
// COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS, DATA, with one SIZE, TYPE and COUNT per field.
struct PcdLayout {
  bool ascii = false;
  uint64_t points = 0;
  size_t values_per_point = 0;  // Σ COUNT
  std::vector<char> types;      // per value: F, I or U
  size_t body_offset = 0;       // the first byte after the DATA line
};

constexpr uint64_t kMaxValuesPerPoint = 4096;

PcdLayout check_pcd_header(const std::string& head) {
  auto refuse = [](const std::string& why) {
    throw RegistrationError("bad_cloud", "the PCD header is malformed: " + why);
  };
  static const std::vector<std::string> kOrder = {"VERSION", "FIELDS", "SIZE",   "TYPE",
                                                  "COUNT",   "WIDTH",  "HEIGHT", "VIEWPOINT",
                                                  "POINTS",  "DATA"};
  std::istringstream lines(head);
  std::string line;
  size_t next = 0;
  std::map<std::string, std::vector<std::string>> seen;
  size_t consumed = 0;
  while (std::getline(lines, line)) {
    consumed += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key;
    words >> key;
    size_t at = next;
    while (at < kOrder.size() && kOrder[at] != key) ++at;
    if (at == kOrder.size()) refuse("unexpected line '" + line.substr(0, 40) + "'");
    next = at + 1;
    std::vector<std::string> values;
    for (std::string v; words >> v;) values.push_back(v);
    if (values.empty()) refuse(key + " has no value");
    seen[key] = values;
    if (key == "DATA") break;
  }
  for (const char* key : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS", "DATA"})
    if (!seen.count(key)) refuse(std::string("no ") + key + " line");
  const size_t fields = seen["FIELDS"].size();
  for (const char* key : {"SIZE", "TYPE", "COUNT"})
    if (seen.count(key) && seen[key].size() != fields)
      refuse(std::string(key) + " lists " + std::to_string(seen[key].size()) + " values for " +
             std::to_string(fields) + " fields");
  for (const auto& v : seen["SIZE"])
    if (v != "1" && v != "2" && v != "4" && v != "8") refuse("SIZE " + v + " is not 1, 2, 4 or 8");
  for (const auto& v : seen["TYPE"])
    if (v != "I" && v != "U" && v != "F") refuse("TYPE " + v + " is not I, U or F");
  auto number = [&](const std::string& key) {
    const std::string& v = seen[key][0];
    if (v.empty() || v.size() > 12 || v.find_first_not_of("0123456789") != std::string::npos)
      refuse(key + " '" + v + "' is not a count");
    return std::stoull(v);
  };
  if (seen.count("COUNT"))
    for (const auto& v : seen["COUNT"])
      if (v.empty() || v.size() > 6 || v.find_first_not_of("0123456789") != std::string::npos ||
          v == "0")
        refuse("COUNT '" + v + "' is not a positive count");
  const uint64_t width = number("WIDTH"), height = number("HEIGHT");
  if (height != 0 && width > number("POINTS") / height) refuse("WIDTH × HEIGHT is not POINTS");
  if (width * height != number("POINTS")) refuse("WIDTH × HEIGHT is not POINTS");
  const std::string& data = seen["DATA"][0];
  if (data != "ascii" && data != "binary" && data != "binary_compressed")
    refuse("DATA '" + data + "' is not ascii, binary or binary_compressed");
  PcdLayout layout;
  layout.ascii = data == "ascii";
  layout.points = number("POINTS");
  layout.body_offset = std::min(consumed, head.size());
  // Values a point holds, before anything is sized by them: 5000 fields of COUNT 999999 in a
  // 64 KiB header would have built a 5 GB table here.
  uint64_t values = 0;
  for (size_t f = 0; f < fields; ++f)
    values += seen.count("COUNT") ? std::stoull(seen["COUNT"][f]) : 1;
  if (values > kMaxValuesPerPoint)
    refuse("a point holds " + std::to_string(values) + " values; at most " +
           std::to_string(kMaxValuesPerPoint) + " are read");
  for (size_t f = 0; f < fields; ++f) {
    const size_t count = seen.count("COUNT") ? std::stoul(seen["COUNT"][f]) : 1;
    // (Padding fields, "_", take their COUNT of values on an ASCII line too: PCL's own
    // writer puts them there, as in the PCL face templates.)
    layout.values_per_point += count;
    layout.types.insert(layout.types.end(), count, seen["TYPE"][f][0]);
  }
  return layout;
}

// PCL 1.13's ASCII PCD reader crashed (SEGV in readBodyASCII) on bodies whose lines did not
// match the header (fuzz_point_cloud). Only a body of exactly POINTS lines, each of Σ COUNT
// numbers of the declared types, reaches it.
void check_pcd_ascii_body(std::string_view body, const PcdLayout& layout) {
  uint64_t point = 0;
  size_t at = 0;
  while (at < body.size()) {
    size_t end = body.find('\n', at);
    if (end == std::string_view::npos) end = body.size();
    std::string_view line = body.substr(at, end - at);
    at = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    if (++point > layout.points)
      throw RegistrationError("bad_cloud", "the PCD body holds more than the " +
                                               std::to_string(layout.points) + " points declared");
    size_t value = 0, p = 0;
    while (p < line.size()) {
      while (p < line.size() && (line[p] == ' ' || line[p] == '\t')) ++p;
      if (p == line.size()) break;
      size_t q = p;
      while (q < line.size() && line[q] != ' ' && line[q] != '\t') ++q;
      const std::string_view token = line.substr(p, q - p);
      p = q;
      if (value == layout.values_per_point) {
        value = layout.values_per_point + 1;  // one too many: refused below
        break;
      }
      const char* first = token.data();
      const char* last = token.data() + token.size();
      std::from_chars_result r{};
      if (layout.types[value] == 'F') {
        double v = 0;
        r = std::from_chars(first, last, v);
      } else if (layout.types[value] == 'U') {
        unsigned long long v = 0;  // a U 8 value may exceed a long long
        r = std::from_chars(first, last, v);
      } else {
        long long v = 0;
        r = std::from_chars(first, last, v);
      }
      if (r.ec != std::errc() || r.ptr != last)
        throw RegistrationError("bad_cloud", "PCD point " + std::to_string(point) + ": '" +
                                                 std::string(token.substr(0, 20)) +
                                                 "' is not a number of its field's type");
      ++value;
    }
    if (value != layout.values_per_point)
      throw RegistrationError("bad_cloud",
                              "PCD point " + std::to_string(point) + " does not have the " +
                                  std::to_string(layout.values_per_point) + " values declared");
  }
  if (point != layout.points)
    throw RegistrationError("bad_cloud", "the PCD body holds " + std::to_string(point) +
                                             " points; the header declares " +
                                             std::to_string(layout.points));
}

// PCL 1.13's PLY parser corrupted its heap on a header that was not PLY ("ply" and then a
// PCD header: fuzz/contained). Only a header that follows PLY's grammar, with a vertex
// element of scalar properties, reaches it.
void check_ply_cloud_header(const std::string& head, uint64_t file_bytes) {
  geometry::PlyHeader h;
  try {
    h = geometry::parse_ply_header(head, file_bytes);
  } catch (const geometry::PlyHeaderError& e) {
    throw RegistrationError("bad_cloud", e.what());
  }
  const geometry::PlyElement* vertex = h.element("vertex");
  if (vertex == nullptr) throw RegistrationError("bad_cloud", "the PLY file has no vertex element");
  for (const auto& p : vertex->properties)
    if (!p.count_type.empty())
      throw RegistrationError("bad_cloud", "the PLY vertex property '" + p.name + "' is a list");
}

// PCL's readers build a generic cloud from the header; a header whose fields, sizes and
// data disagree (a property listed twice, no vertex element) made fromPCLPointCloud2 read
// past its buffer (found by fuzz_point_cloud). Checked here before any point is copied.
void check_blob(const pcl::PCLPointCloud2& blob) {
  const uint64_t points = uint64_t{blob.width} * blob.height;
  // (PCL's conversion takes &cloud[0] even of an empty cloud: UBSan, found by fuzzing.)
  if (points == 0) throw RegistrationError("bad_cloud", "the cloud holds no points");
  if (uint64_t{blob.point_step} * points > blob.data.size() ||
      (points > 0 && blob.row_step < uint64_t{blob.point_step} * blob.width))
    throw RegistrationError("bad_cloud", "the cloud's header and its data disagree in size");
  for (const char* axis : {"x", "y", "z"}) {
    int found = 0;
    for (const auto& f : blob.fields)
      if (f.name == axis) {
        ++found;
        const uint64_t bytes = f.datatype == pcl::PCLPointField::FLOAT32   ? 4
                               : f.datatype == pcl::PCLPointField::FLOAT64 ? 8
                                                                           : 0;
        if (bytes == 0)
          throw RegistrationError("bad_cloud", std::string("field ") + axis + " is not a float");
        if (f.offset + bytes > blob.point_step)
          throw RegistrationError("bad_cloud",
                                  std::string("field ") + axis + " lies outside its point");
      }
    if (found != 1)
      throw RegistrationError("bad_cloud", std::string("the cloud has ") + std::to_string(found) +
                                               " fields named " + axis + "; it needs exactly one");
  }
}

}  // namespace

Cloud read_cloud_file(const std::filesystem::path& file, CloudUnit unit) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RegistrationError("bad_cloud", "cannot read " + file.string());
  std::string head(512, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  const CloudFormat format = sniff_format(head);
  {
    std::string header(64 * 1024, '\0');
    in.clear();  // a file under 512 bytes left eof set, and seekg would fail: no header read
    in.seekg(0);
    in.read(header.data(), static_cast<std::streamsize>(header.size()));
    header.resize(static_cast<size_t>(in.gcount()));
    const uint64_t file_bytes = std::filesystem::file_size(file);
    std::optional<PcdLayout> pcd;
    if (format == CloudFormat::kPcd) pcd = check_pcd_header(header);
    if (format == CloudFormat::kPly) check_ply_cloud_header(header, file_bytes);
    check_declared_points(header, file_bytes, format);
    if (pcd && pcd->ascii) {
      // (check_declared_points bounds the file by its point count: at most 2 bytes a point
      // is assumed, so this read is at most the file, which the route's limit bounds.)
      std::string body(file_bytes - std::min<uint64_t>(file_bytes, pcd->body_offset), '\0');
      in.clear();
      in.seekg(static_cast<std::streamoff>(pcd->body_offset));
      in.read(body.data(), static_cast<std::streamsize>(body.size()));
      body.resize(static_cast<size_t>(in.gcount()));
      check_pcd_ascii_body(body, *pcd);
    }
  }
  pcl::PCLPointCloud2 blob;
  // PCL prints its own complaints to stderr; the caller gets ours.
  const int rc = format == CloudFormat::kPcd ? pcl::io::loadPCDFile(file.string(), blob)
                                             : pcl::io::loadPLYFile(file.string(), blob);
  if (rc >= 0) check_blob(blob);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  if (rc >= 0) pcl::fromPCLPointCloud2(blob, cloud);
  if (rc < 0)
    throw RegistrationError("bad_cloud",
                            std::string("the ") + (format == CloudFormat::kPcd ? "PCD" : "PLY") +
                                " file could not be parsed (PCL error " + std::to_string(rc) + ")");
  Cloud out = to_mm(cloud, unit);
  if (out.size() < 100)
    throw RegistrationError("bad_cloud", "the cloud has " + std::to_string(out.size()) +
                                             " finite points; registration needs at least 100");
  return out;
}

Cloud read_cloud(std::string_view bytes, CloudUnit unit, const std::filesystem::path& scratch_dir) {
  static std::atomic<uint64_t> counter{0};
  std::filesystem::create_directories(scratch_dir);
  const auto file = scratch_dir / ("cloud-" + std::to_string(::getpid()) + "-" +
                                   std::to_string(counter++) + ".tmp");
  {
    std::ofstream out(file, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw RegistrationError("io_error", "cannot write a scratch file for the cloud");
  }
  struct Remove {
    std::filesystem::path f;
    ~Remove() {
      std::error_code ec;
      std::filesystem::remove(f, ec);
    }
  } remove{file};
  return read_cloud_file(file, unit);
}

void write_pcd(const std::filesystem::path& file, const Cloud& cloud_mm, CloudUnit unit) {
  const double scale = unit == CloudUnit::kMetre ? 1e-3 : 1.0;
  pcl::PointCloud<pcl::PointXYZ> c;
  c.reserve(cloud_mm.size());
  for (const auto& p : cloud_mm)
    c.emplace_back(float(scale * p.x()), float(scale * p.y()), float(scale * p.z()));
  if (pcl::io::savePCDFileBinary(file.string(), c) < 0)
    throw RegistrationError("io_error", "cannot write " + file.string());
}

Cloud sample_surface(const geometry::TriangleMesh& mesh, double spacing_mm, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double per_mm2 = 1.0 / (spacing_mm * spacing_mm);
  Cloud out;
  double carry = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d &a = mesh.vertices_mm[t[0]], &b = mesh.vertices_mm[t[1]],
                          &c = mesh.vertices_mm[t[2]];
    carry += 0.5 * (b - a).cross(c - a).norm() * per_mm2;
    for (; carry >= 1; carry -= 1) {
      double r1 = u(rng), r2 = u(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      out.push_back(a + r1 * (b - a) + r2 * (c - a));
    }
  }
  return out;
}

}  // namespace cranio::registration
