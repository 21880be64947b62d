#pragma once

// Order statistics of samples, for reports and summaries.
#include <algorithm>
#include <cmath>
#include <vector>

namespace pallet {

// The p-quantile (p in [0, 1]) of `v` by linear interpolation between the order statistics
// (p = 1 is the largest); 0 for no samples.
inline double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double at = p * (v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(at));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (at - i) * (v[j] - v[i]);
}

}  // namespace pallet
