// sin(x) to within 6e-8 for |x| < 1e6, several times faster than libm's: the simulator's
// diploë density evaluates four waves for every piece of bone the cutter removes (a fifth of a
// spiral trial's time went to libm's sin). A texture, not a physical constant, needs no more.
#pragma once

#include <cmath>

namespace cranio::util {

inline double fast_sin(double x) {
  constexpr double kTwoPi = 6.283185307179586, kPi = 3.141592653589793;
  constexpr double kHalfPi = 1.5707963267948966;
  x -= kTwoPi * std::floor(x * (1 / kTwoPi) + 0.5);  // [−π, π]
  if (x > kHalfPi)
    x = kPi - x;
  else if (x < -kHalfPi)
    x = -kPi - x;  // [−π/2, π/2], where the odd series to x¹¹ is within 6e-8
  const double x2 = x * x;
  return x * (1 + x2 * (-1.0 / 6 +
                        x2 * (1.0 / 120 +
                              x2 * (-1.0 / 5040 + x2 * (1.0 / 362880 + x2 * (-1.0 / 39916800))))));
}

}  // namespace cranio::util
