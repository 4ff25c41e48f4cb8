// PLY headers are checked against the grammar before assimp or PCL reads them: both trust
// the header, and fuzzing found each failing inside the library on one that was not PLY.
#include "geometry/ply_header.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "geometry/mesh_io.h"
#include "registration/point_cloud.h"

namespace cranio::geometry {
namespace {

const std::string kTriangle =
    "ply\nformat ascii 1.0\ncomment one triangle\nelement vertex 3\nproperty float x\n"
    "property float y\nproperty float z\nelement face 1\n"
    "property list uchar int vertex_indices\nend_header\n0 0 0\n30 0 0\n0 30 0\n3 0 1 2\n";

std::string refusal(const std::string& bytes) {
  try {
    parse_ply_header(bytes);
  } catch (const PlyHeaderError& e) {
    return e.what();
  }
  return "accepted";
}

std::string with(std::string text, const std::string& from, const std::string& to) {
  text.replace(text.find(from), from.size(), to);
  return text;
}

TEST(PlyHeader, AWellFormedHeaderGivesItsElementsAndWhereTheBodyStarts) {
  const PlyHeader h = parse_ply_header(kTriangle);
  EXPECT_EQ(h.format, "ascii");
  ASSERT_EQ(h.elements.size(), 2u);
  EXPECT_EQ(h.elements[0].name, "vertex");
  EXPECT_EQ(h.elements[0].count, 3u);
  EXPECT_EQ(h.elements[0].properties.size(), 3u);
  EXPECT_EQ(h.elements[1].properties[0].count_type, "uchar");
  EXPECT_EQ(kTriangle.substr(h.body_offset, 6), "0 0 0\n");
  // CRLF line ends are PLY too.
  std::string crlf;
  for (char c : kTriangle) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  EXPECT_EQ(parse_ply_header(crlf).elements.size(), 2u);
}

TEST(PlyHeader, EachBreachOfTheGrammarIsNamed) {
  const std::pair<std::string, std::string> cases[] = {
      {with(kTriangle, "ply\n", "\x02ply\n"), "first line is not 'ply'"},
      {with(kTriangle, "ply\n", "plyx\n"), "first line is not 'ply'"},
      {with(kTriangle, "format ascii 1.0\n", ""), "element before the format line"},
      {with(kTriangle, "format ascii 1.0", "format ebcdic 1.0"), "format must be"},
      {with(kTriangle, "1.0", "2.0"), "is not 1.0"},
      {with(kTriangle, "comment one triangle\n", "format ascii 1.0\n"), "second format line"},
      {with(kTriangle, "vertex 3", "vertex -3"), "element needs a name and a count"},
      {with(kTriangle, "vertex 3", "vertex 3x"), "element needs a name and a count"},
      {with(kTriangle, "property float y", "property quad y"), "known type and a name"},
      {with(kTriangle, "property float y", "property float x"), "'x' is listed twice"},
      {with(kTriangle, "list uchar int", "list float int"), "not an integer type"},
      {with(kTriangle, "list uchar int", "list uchar blob"), "unknown type 'blob'"},
      {with(kTriangle, "comment one triangle\n", "f# .PCD v.7\n"), "unexpected line"},
      {with(kTriangle, "comment one triangle\n", "\n"), "an empty line"},
      {with(kTriangle, "comment one", "comment \xf6ne"), "not printable ASCII"},
      {with(kTriangle, "\nend_header", " end_header"), "not on a line of its own"},
      {with(kTriangle, "end_header\n", "end_headerX\n"), "holds more than end_header"},
      {with(kTriangle, "end_header", "end"), "no end_header"},
      {with(kTriangle, "face 1", "face 100"), "need at least 218 bytes"},
  };
  for (const auto& [bytes, why] : cases) {
    const std::string got = refusal(bytes);
    EXPECT_NE(got.find(why), std::string::npos)
        << "expected '" << why << "', got '" << got << "' for\n"
        << bytes.substr(0, 200);
  }
  // An element of no properties takes no bytes: its count escaped the size check.
  EXPECT_NE(
      refusal(with(kTriangle, "element face 1\n", "element junk 999999999999\nelement face 1\n"))
          .find("'junk' declares 999999999999 items but no properties"),
      std::string::npos);
  // A property with no element to belong to.
  EXPECT_NE(refusal("ply\nformat ascii 1.0\nproperty float x\nend_header\n").find("before any"),
            std::string::npos);
}

TEST(PlyHeader, BinaryCountsAreCheckedAgainstTheWholeFileWhenOnlyItsStartIsGiven) {
  const std::string head =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  EXPECT_NE(refusal(head).find("need at least 12000 bytes"), std::string::npos);
  EXPECT_NO_THROW(parse_ply_header(head, head.size() + 12000));
  EXPECT_THROW(parse_ply_header(head, head.size() + 11999), PlyHeaderError);
}

// The two inputs fuzzing found crashing the libraries themselves (fuzz/regressions): each
// is refused by the header check before assimp or PCL sees it.
std::string fuzz_input(const std::string& target, const std::string& name) {
  std::ifstream in(std::string(CRANIO_FUZZ_REGRESSIONS) + "/" + target + "/" + name,
                   std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  EXPECT_FALSE(bytes.empty()) << target << "/" << name;
  return bytes;
}

TEST(PlyHeader, TheFaceThatAbortedAssimpsTriangulationIsRefusedAsAMesh) {
  std::string bytes = fuzz_input("fuzz_model_import", "assimp-triangulate-assert");
  bytes.erase(0, 1);  // the harness's first byte picks the name (here .ply)
  try {
    read_mesh(bytes, MeshFormat::kPly);
    FAIL() << "accepted";
  } catch (const MeshIoError& e) {
    EXPECT_NE(std::string(e.what()).find("face 0 has no vertex indices"), std::string::npos)
        << e.what();
  }
}

TEST(PlyHeader, APcdHeaderBehindPlysMagicIsRefusedBeforePclsPlyParser) {
  EXPECT_NE(refusal("ply\nf# .PCD v.7\nend_header\n").find("unexpected line 'f# .PCD"),
            std::string::npos);
  const std::string bytes = fuzz_input("fuzz_point_cloud", "pcl-ply-heap-corruption");
  try {
    registration::read_cloud(bytes, registration::CloudUnit::kMetre,
                             std::filesystem::temp_directory_path());
    FAIL() << "accepted";
  } catch (const registration::RegistrationError& e) {
    EXPECT_NE(std::string(e.what()).find("PLY header"), std::string::npos) << e.what();
  }
}

TEST(PlyHeader, ACloudFileUnder512BytesHasItsHeaderCheckedToo) {
  // The cloud reader sniffs 512 bytes, then rereads the header: on a shorter file the first
  // read left eof set, the reread read nothing and every header check passed an empty one.
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  ply.append(12, '\0');
  ASSERT_LT(ply.size(), 512u);
  try {
    registration::read_cloud(ply, registration::CloudUnit::kMetre,
                             std::filesystem::temp_directory_path());
    FAIL() << "accepted";
  } catch (const registration::RegistrationError& e) {
    EXPECT_NE(std::string(e.what()).find("need at least 12000000000 bytes"), std::string::npos)
        << e.what();
  }
}

TEST(PlyHeader, AMeshIsReadOnlyByTheReaderOfItsNamedFormat) {
  // assimp picks its reader by content; a PLY named .obj would go to the PLY reader. Only the
  // named format's reader is registered, so it fails as OBJ (assimp's OBJ reader finds no
  // faces in it) instead of being read as something else.
  EXPECT_EQ(read_mesh(kTriangle, MeshFormat::kPly).triangles.size(), 1u);
  EXPECT_THROW(read_mesh(kTriangle.substr(4), MeshFormat::kStl), MeshIoError);
}

}  // namespace
}  // namespace cranio::geometry
