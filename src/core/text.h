#pragma once

// Numbers in the programs' and reports' text.
#include <cmath>
#include <cstdio>
#include <string>

namespace pallet {

// `value` with `decimals` digits after the point; "-" for a value that is not finite.
inline std::string Fixed(double value, int decimals) {
  if (!std::isfinite(value)) return "-";
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", decimals, value);
  return text;
}

}  // namespace pallet
