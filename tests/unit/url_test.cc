#include "http/url.h"

#include <gtest/gtest.h>

namespace cranio::server {
namespace {

TEST(ParseTarget, SplitsPathAndDecodesQuery) {
  auto t = parse_target("/api/v1/audit?limit=5&who=a+b%21&flag");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->path, "/api/v1/audit");
  EXPECT_EQ(t->query.at("limit"), "5");
  EXPECT_EQ(t->query.at("who"), "a b!");
  EXPECT_EQ(t->query.at("flag"), "");
}

TEST(ParseTarget, DecodesEscapedDotsSoTraversalChecksSeeThem) {
  auto t = parse_target("/%2e%2e/etc/passwd");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->path, "/../etc/passwd");
}

TEST(ParseTarget, RejectsMalformedTargets) {
  EXPECT_FALSE(parse_target(""));
  EXPECT_FALSE(parse_target("http://example/"));  // absolute-form is not served
  EXPECT_FALSE(parse_target("/a%zz"));
  EXPECT_FALSE(parse_target("/a%2"));
  EXPECT_FALSE(parse_target("/a%00b"));
  EXPECT_FALSE(parse_target("/ok?x=%0"));
}

TEST(PercentDecode, PlusIsSpaceOnlyInQueries) {
  EXPECT_EQ(*percent_decode("a+b", false), "a+b");
  EXPECT_EQ(*percent_decode("a+b", true), "a b");
}

}  // namespace
}  // namespace cranio::server
