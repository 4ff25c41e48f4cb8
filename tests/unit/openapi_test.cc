// api/openapi.yaml stays true to the routes: every route craniod registers is documented with
// its method, and every documented operation exists.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>

#include "app.h"
#include "test_dir.h"

namespace cranio::server {
namespace {

using Operation = std::pair<std::string, std::string>;  // method (lower case), path

std::set<Operation> documented() {
  std::ifstream in(CRANIO_OPENAPI_PATH);
  std::set<Operation> ops;
  std::string line, path;
  bool in_paths = false;
  const std::regex path_re(R"(^  (/\S*):\s*$)");
  const std::regex method_re(R"(^    (get|put|post|delete|patch|head|options):)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (line.rfind("paths:", 0) == 0)
      in_paths = true;
    else if (!line.empty() && line[0] != ' ')
      in_paths = false;
    if (!in_paths) continue;
    if (std::regex_match(line, m, path_re))
      path = m[1];
    else if (std::regex_search(line, m, method_re))
      ops.insert({m[1], path});
  }
  return ops;
}

TEST(OpenApi, DocumentsExactlyTheRoutesCraniodServes) {
  testing::TempDir dir;
  Config config;
  config.data_dir = dir.path();
  App app(config);
  std::set<Operation> served;
  for (const auto& r : app.router().routes()) {
    std::string method(http::to_string(r.verb));
    for (auto& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    served.insert({method, r.pattern});
  }
  for (const auto& r : app.router().websocket_routes()) served.insert({"get", r.pattern});
  const auto docs = documented();
  ASSERT_FALSE(docs.empty()) << "could not read " << CRANIO_OPENAPI_PATH;
  for (const auto& op : served)
    EXPECT_TRUE(docs.count(op)) << op.first << " " << op.second
                                << " is served but not in openapi.yaml";
  for (const auto& op : docs)
    EXPECT_TRUE(served.count(op)) << op.first << " " << op.second
                                  << " is documented but not served";
}

}  // namespace
}  // namespace cranio::server
