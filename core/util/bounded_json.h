// JSON from outside the process (request bodies, WebSocket messages, files a user uploads),
// parsed with limits checked while reading, before any value is built: nlohmann's copy,
// comparison and dump recurse, so a document nested 100,000 deep that it parses happily
// overflows the stack the first time it is copied. Non-finite numbers ("1e400" reads as
// infinity) are refused too: no field of this API may be infinite.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cranio {

struct JsonLimits {
  int max_depth = 64;  // objects and arrays nested inside each other
};

class JsonInputError : public std::runtime_error {
 public:
  enum class Kind { kSyntax, kTooDeep, kNotFinite };
  JsonInputError(Kind kind, const std::string& message, size_t byte, std::string pointer)
      : std::runtime_error(message), kind_(kind), byte_(byte), pointer_(std::move(pointer)) {}
  Kind kind() const { return kind_; }
  size_t byte() const { return byte_; }  // syntax errors: offset of the offending token
  // Where in the document, as a JSON pointer ("/center_mm/2"); empty for syntax errors.
  const std::string& pointer() const { return pointer_; }

 private:
  Kind kind_;
  size_t byte_;
  std::string pointer_;
};

// Throws JsonInputError naming what is wrong and where.
nlohmann::json parse_bounded_json(std::string_view text, const JsonLimits& limits = {});
// The same, with a discarded value (is_discarded()) instead of the exception: for messages
// answered with a generic "bad message".
nlohmann::json parse_bounded_json_or_discarded(std::string_view text,
                                               const JsonLimits& limits = {});

}  // namespace cranio
