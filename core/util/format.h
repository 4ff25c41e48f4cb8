// Numbers in messages for people: "2 mm", "0.25 mm", not std::to_string's "2.000000".
#pragma once

#include <sstream>
#include <string>

namespace cranio {

inline std::string fmt_number(double value, int significant_digits = 4) {
  std::ostringstream s;
  s.precision(significant_digits);
  s << value;
  return s.str();
}

}  // namespace cranio
