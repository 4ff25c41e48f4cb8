#include "config.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "config_check.h"

#include <fstream>

#include "test_dir.h"

namespace cranio::server {
namespace {

ParsedArgs parse(std::vector<std::string> args) {
  args.insert(args.begin(), "craniod");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return parse_args(static_cast<int>(argv.size()), argv.data());
}

TEST(Config, FlagsOverrideTheConfigFile) {
  testing::TempDir dir;
  const auto file = dir.path() / "craniod.json";
  std::ofstream(file) << R"({"port": 9000, "data_dir": "state", "plugin_dirs": ["p1", "/abs/p2"],
                             "max_body_bytes": 4096, "threads": 3})";
  auto parsed = parse({"--config", file.string(), "--port", "9100"});
  EXPECT_EQ(parsed.config.port, 9100);
  EXPECT_EQ(parsed.config.data_dir, dir.path() / "state");  // relative to the file
  ASSERT_EQ(parsed.config.plugin_dirs.size(), 2u);
  EXPECT_EQ(parsed.config.plugin_dirs[1], "/abs/p2");
  EXPECT_EQ(parsed.config.max_body_bytes, 4096u);
  EXPECT_EQ(parsed.config.threads, 3);
}

TEST(Config, BadConfigFilesNameTheProblem) {
  testing::TempDir dir;
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    const auto file = dir.path() / "bad.json";
    std::ofstream(file, std::ios::trunc) << text;
    try {
      parse({"--config", file.string()});
      ADD_FAILURE() << "accepted " << text;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("{", "not valid JSON");
  expect_error(R"({"prot": 1})", "unknown key 'prot'");
  expect_error(R"({"port": "80"})", "'port' must be an integer");
  expect_error(R"({"port": 70000})", "outside");
  expect_error("[]", "JSON object");
}

TEST(Config, BadFlagsAreErrors) {
  EXPECT_THROW(parse({"--port", "-1"}), ConfigError);
  EXPECT_THROW(parse({"--no-such-flag"}), ConfigError);
  EXPECT_THROW(parse({"--threads", "0"}), ConfigError);
  EXPECT_THROW(parse({"--config", "/nonexistent.json"}), ConfigError);
}

TEST(Config, HelpAndVersionExitEarly) {
  auto help = parse({"--help"});
  EXPECT_TRUE(help.exit_now);
  EXPECT_NE(help.message.find("--plugin-dir"), std::string::npos);
  EXPECT_TRUE(parse({"--version"}).exit_now);
}

TEST(Config, IgtlFlagsAndTheirRanges) {
  EXPECT_EQ(parse({}).config.igtl_port, 18944);
  EXPECT_EQ(parse({"--igtl-port", "0"}).config.igtl_port, 0);
  EXPECT_EQ(parse({"--igtl-bind", "10.1.2.3"}).config.igtl_bind, "10.1.2.3");
  try {
    parse({"--igtl-port", "70000"});
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--igtl-port must be in [0, 65535]"), std::string::npos);
  }
  EXPECT_TRUE(parse({"--check-config"}).check_only);
}

bool has(const std::vector<std::string>& lines, const std::string& part) {
  return std::any_of(lines.begin(), lines.end(),
                     [&](const std::string& l) { return l.find(part) != std::string::npos; });
}

TEST(ConfigCheck, AUsableConfigIsSaidSoAndCreatesNothing) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir.path() / "plugins");
  std::ofstream(dir.path() / "plugins" / "x.so") << "";
  Config c;
  c.data_dir = dir.path() / "data" / "new";
  c.plugin_dirs = {dir.path() / "plugins"};
  const ConfigCheck check = check_config(c);
  EXPECT_TRUE(check.problems.empty()) << check.problems.front();
  EXPECT_TRUE(has(check.notes, "(will be created)"));
  EXPECT_TRUE(has(check.notes, "1 plugin files"));
  EXPECT_FALSE(std::filesystem::exists(c.data_dir));
}

TEST(ConfigCheck, EachProblemIsNamed) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir.path() / "empty");
  std::ofstream(dir.path() / "a-file") << "x";
  Config c;
  c.data_dir = dir.path() / "a-file";
  c.plugin_dirs = {dir.path() / "empty", dir.path() / "missing"};
  c.web_root = dir.path() / "empty";
  c.cell_dir = dir.path() / "empty";
  c.bind_address = "localhost";  // a name, not an address: Beast binds addresses
  c.igtl_bind = "10.0.0.x";
  c.igtl_port = c.port = 9000;
  const ConfigCheck check = check_config(c);
  for (const char* want :
       {"is not a folder", "holds no .so file", "missing is not a folder", "has no index.html",
        "has no iiwa14.urdf", "bind 'localhost' is not an IP address",
        "igtl_bind '10.0.0.x' is not an IP address", "is also the HTTP port"})
    EXPECT_TRUE(has(check.problems, want)) << want;
  Config under_a_file;
  under_a_file.data_dir = dir.path() / "a-file" / "data";
  under_a_file.plugin_dirs = {dir.path() / "empty"};
  EXPECT_TRUE(has(check_config(under_a_file).problems, "cannot be created"));
}

}  // namespace
}  // namespace cranio::server
