#include "util/bounded_json.h"

#include <gtest/gtest.h>

namespace cranio {
namespace {

JsonInputError error_of(const std::string& text) {
  try {
    parse_bounded_json(text);
  } catch (const JsonInputError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 80);
  return {JsonInputError::Kind::kSyntax, "", 0, ""};
}

TEST(BoundedJson, AcceptsWhatTheApiSends) {
  const auto j = parse_bounded_json(R"({"center_mm":[1,2.5,-3e2],"name":"a/b~c","ok":true})");
  EXPECT_DOUBLE_EQ(j["center_mm"][2].get<double>(), -300.0);
}

TEST(BoundedJson, RefusesA200000DeepDocumentWithoutBuildingIt) {
  // The hand-eye body that killed craniod: copying or dumping it recursed off the stack.
  const std::string text = R"({"pairs":[{"T_base_flange":)" + std::string(200000, '[') +
                           std::string(200000, ']') + "}]}";
  const auto e = error_of(text);
  EXPECT_EQ(e.kind(), JsonInputError::Kind::kTooDeep);
  EXPECT_NE(std::string(e.what()).find("deeper than 64"), std::string::npos) << e.what();
  EXPECT_EQ(e.pointer().rfind("/pairs/0/T_base_flange/0/0", 0), 0u) << e.pointer();
}

TEST(BoundedJson, SixtyFourLevelsAreAllowedSixtyFiveAreNot) {
  EXPECT_NO_THROW(parse_bounded_json(std::string(64, '[') + std::string(64, ']')));
  EXPECT_EQ(error_of(std::string(65, '[') + std::string(65, ']')).kind(),
            JsonInputError::Kind::kTooDeep);
}

TEST(BoundedJson, AnInfiniteNumberIsRefusedNamingItsField) {
  const auto e = error_of(R"({"center_mm":[0,0,1e400],"radius_mm":5})");
  EXPECT_EQ(e.kind(), JsonInputError::Kind::kNotFinite);
  EXPECT_EQ(e.pointer(), "/center_mm/2");
  EXPECT_NE(std::string(e.what()).find("1e400"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("at /center_mm/2"), std::string::npos) << e.what();
  EXPECT_EQ(error_of(R"({"a/b":{"x~":-1e999}})").pointer(), "/a~1b/x~0");
}

TEST(BoundedJson, ThePointerCountsPastNestedValues) {
  EXPECT_EQ(error_of(R"([[1,2],{"k":[3]},"s",1e500])").pointer(), "/3");
}

TEST(BoundedJson, SyntaxErrorsGiveTheByte) {
  const auto e = error_of(R"({"a": tru})");
  EXPECT_EQ(e.kind(), JsonInputError::Kind::kSyntax);
  EXPECT_GT(e.byte(), 5u);
}

}  // namespace
}  // namespace cranio
