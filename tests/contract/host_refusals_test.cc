// The host refuses every broken fixture with the right reason, and still loads the good one.
#include <gtest/gtest.h>

#include <map>

#include "plugin_host/plugin_host.h"

namespace cranio::plugins {
namespace {

class HostRefusals : public ::testing::Test {
 protected:
  void SetUp() override {
    host_ = std::make_unique<PluginHost>(std::filesystem::temp_directory_path());
    host_->load_folder(CRANIO_FIXTURE_DIR);
    for (const auto& r : host_->refused()) by_file_[r.path.filename().string()] = r;
  }
  const RefusedPlugin& refused(const std::string& file) {
    auto it = by_file_.find(file);
    if (it == by_file_.end()) {
      ADD_FAILURE() << file << " was not refused";
      static RefusedPlugin none;
      return none;
    }
    return it->second;
  }
  std::unique_ptr<PluginHost> host_;
  std::map<std::string, RefusedPlugin> by_file_;
};

TEST_F(HostRefusals, GoodFixtureLoadsBesideBrokenOnes) {
  ASSERT_EQ(host_->loaded().size(), 1u);
  EXPECT_EQ(host_->loaded()[0].name, "fixture-good");
  EXPECT_EQ(host_->loaded()[0].kind, CRANIO_KIND_PLANNER);
  EXPECT_NE(host_->find("fixture-good"), nullptr);
}

TEST_F(HostRefusals, WrongMajorIsRefused) {
  const auto& r = refused("wrong_major.so");
  EXPECT_EQ(r.code, "abi_major_mismatch");
  EXPECT_NE(r.reason.find("2."), std::string::npos) << r.reason;
}

TEST_F(HostRefusals, NewerMinorIsRefused) {
  const auto& r = refused("newer_minor.so");
  EXPECT_EQ(r.code, "abi_minor_newer");
  EXPECT_NE(r.reason.find("upgrade craniod"), std::string::npos) << r.reason;
}

TEST_F(HostRefusals, MissingEntrySymbolIsRefused) {
  EXPECT_EQ(refused("no_entry.so").code, "missing_entry_symbol");
}

TEST_F(HostRefusals, NullDescriptorIsRefused) {
  EXPECT_EQ(refused("null_descriptor.so").code, "null_descriptor");
}

TEST_F(HostRefusals, ShortDescriptorIsRefused) {
  const auto& r = refused("short_descriptor.so");
  EXPECT_EQ(r.code, "short_descriptor");
  EXPECT_NE(r.reason.find("24"), std::string::npos) << r.reason;
}

TEST_F(HostRefusals, UnknownKindIsRefused) {
  const auto& r = refused("unknown_kind.so");
  EXPECT_EQ(r.code, "unknown_kind");
  EXPECT_EQ(r.name, "fixture-unknown-kind");
}

TEST_F(HostRefusals, FailingInitIsRefusedWithThePluginsMessage) {
  const auto& r = refused("init_fails.so");
  EXPECT_EQ(r.code, "init_failed");
  EXPECT_NE(r.reason.find("no licence file"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("not_ready"), std::string::npos) << r.reason;
}

TEST_F(HostRefusals, DuplicateNameIsRefused) {
  const auto& r = refused("zz_duplicate_name.so");
  EXPECT_EQ(r.code, "duplicate_name");
  EXPECT_NE(r.reason.find("good.so"), std::string::npos) << r.reason;
}

TEST_F(HostRefusals, NonElfFileIsRefused) {
  EXPECT_EQ(refused("not_elf.so").code, "dlopen_failed");
}

TEST_F(HostRefusals, EveryFixtureIsAccountedFor) {
  EXPECT_EQ(host_->loaded().size() + host_->refused().size(), 10u);
  const auto j = host_->to_json();
  EXPECT_EQ(j["loaded"].size(), 1u);
  EXPECT_EQ(j["refused"].size(), 9u);
  for (const auto& r : j["refused"]) {
    EXPECT_FALSE(r["code"].get<std::string>().empty());
    EXPECT_FALSE(r["reason"].get<std::string>().empty());
  }
}

TEST(PluginHost, MissingFolderIsRecordedNotFatal) {
  PluginHost host(std::filesystem::temp_directory_path());
  host.load_folder("/nonexistent/cranio/plugins");
  ASSERT_EQ(host.refused().size(), 1u);
  EXPECT_EQ(host.refused()[0].code, "missing_folder");
  EXPECT_TRUE(host.loaded().empty());
}

}  // namespace
}  // namespace cranio::plugins
