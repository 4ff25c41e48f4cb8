#include "config.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace cranio::server
