#pragma once

// Whether two windows show the same thing, from their second moments over the same samples: the
// left window's variance, the right's and their covariance. One home for the depth stage's
// validation and cross test and for the localizer's photo-consistency.
#include <cmath>

namespace pallet::internal {

// Zero-mean normalised cross-correlation.
inline float Zncc(float var_l, float var_r, float cov) { return cov / std::sqrt(var_l * var_r); }

// The left window's variance that the right one does not explain with the best gain fitted: for
// a correct match, the two images' noise.
inline float UnexplainedVariance(float var_l, float var_r, float cov) {
  return var_l - cov * cov / var_r;
}

}  // namespace pallet::internal
