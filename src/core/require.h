#pragma once

// The options structs' Check(): a setting out of its range is a programming or configuration
// error, thrown as std::invalid_argument with the sentence that names it.
#include <stdexcept>
#include <string>

namespace pallet {

inline void Require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

inline void Require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

// The same, the sentence after the name of what is checked ("disparity: ").
inline void Require(bool ok, const char* context, const std::string& what) {
  if (!ok) throw std::invalid_argument(context + what);
}

}  // namespace pallet
