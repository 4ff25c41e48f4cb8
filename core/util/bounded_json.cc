#include "util/bounded_json.h"

#include <cmath>
#include <vector>

namespace cranio {
namespace {

using json = nlohmann::json;

// A first pass that builds nothing: it tracks the depth and the JSON pointer of the value
// being read, and stops at the first violation. (json::parse alone would throw out_of_range,
// not parse_error, for "1e400", and say nowhere which field.)
class Screen : public nlohmann::json_sax<json> {
 public:
  explicit Screen(const JsonLimits& limits) : limits_(limits) {}

  bool null() override { return scalar(); }
  bool boolean(bool) override { return scalar(); }
  bool number_integer(number_integer_t) override { return scalar(); }
  bool number_unsigned(number_unsigned_t) override { return scalar(); }
  bool number_float(number_float_t value, const string_t& text) override {
    if (!std::isfinite(value))
      return fail(JsonInputError::Kind::kNotFinite,
                  "number " + text + " is out of range (not a finite double)");
    return scalar();
  }
  bool string(string_t&) override { return scalar(); }
  bool binary(binary_t&) override { return scalar(); }
  bool key(string_t& k) override {
    frames_.back().key = k;
    return true;
  }
  bool start_object(std::size_t) override { return open(false); }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t byte, const std::string&,
                   const nlohmann::detail::exception& e) override {
    // nlohmann reports "1e400" here (out_of_range 406), not as a value: where it is matters.
    if (e.id == 406) {
      fail(JsonInputError::Kind::kNotFinite,
           std::string("number out of range (not a finite double): ") + e.what());
      return false;
    }
    error_ = JsonInputError(JsonInputError::Kind::kSyntax, e.what(), byte, "");
    return false;
  }

  // Set after sax_parse returned false.
  const JsonInputError& error() const { return error_; }

 private:
  struct Frame {
    bool array;
    size_t index = 0;
    std::string key;
  };

  std::string pointer() const {
    std::string out;
    for (const Frame& f : frames_) {
      out += '/';
      if (f.array) {
        out += std::to_string(f.index);
        continue;
      }
      for (char c : f.key) {  // RFC 6901 escapes
        if (c == '~')
          out += "~0";
        else if (c == '/')
          out += "~1";
        else
          out += c;
      }
    }
    return out;
  }

  bool scalar() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
    return true;
  }
  bool open(bool array) {
    if (static_cast<int>(frames_.size()) >= limits_.max_depth)
      return fail(JsonInputError::Kind::kTooDeep,
                  "nested deeper than " + std::to_string(limits_.max_depth) + " levels");
    frames_.push_back(Frame{array, 0, {}});
    return true;
  }
  bool close() {
    frames_.pop_back();
    return scalar();
  }
  bool fail(JsonInputError::Kind kind, const std::string& why) {
    const std::string where = pointer();
    error_ = JsonInputError(
        kind, (where.empty() ? std::string("the document") : "at " + where) + ": " + why, 0, where);
    return false;
  }

  JsonLimits limits_;
  std::vector<Frame> frames_;
  JsonInputError error_{JsonInputError::Kind::kSyntax, "", 0, ""};
};

}  // namespace

json parse_bounded_json(std::string_view text, const JsonLimits& limits) {
  Screen screen(limits);
  if (!json::sax_parse(text, &screen)) throw screen.error();
  return json::parse(text);  // cannot fail now, and nests at most max_depth deep
}

json parse_bounded_json_or_discarded(std::string_view text, const JsonLimits& limits) {
  try {
    return parse_bounded_json(text, limits);
  } catch (const JsonInputError&) {
    return json(json::value_t::discarded);
  }
}

}  // namespace cranio
