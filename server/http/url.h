// Request-target parsing: path and query, percent-decoded.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>

namespace cranio::server {

struct Target {
  std::string path;  // decoded
  std::map<std::string, std::string> query;
};

// std::nullopt for a malformed target: not origin-form, a bad %-escape, or a NUL byte.
std::optional<Target> parse_target(std::string_view target);
std::optional<std::string> percent_decode(std::string_view text, bool plus_is_space);

}  // namespace cranio::server
