#pragma once

// The accuracy tables' error figures: RMS, mean, worst, the share within 2 sigma, the median.
#include <algorithm>
#include <cmath>
#include <vector>

namespace pallet::bench {

inline double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double e : v) s += e * e;
  return v.empty() ? 0.0 : std::sqrt(s / v.size());
}
inline double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double e : v) s += e;
  return v.empty() ? 0.0 : s / v.size();
}
inline double MaxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double e : v) m = std::max(m, std::abs(e));
  return m;
}
// The share (%) of errors e[i] within 2 s[i].
inline double Within2Sigma(const std::vector<double>& e, const std::vector<double>& s) {
  int n = 0;
  for (size_t i = 0; i < e.size(); ++i) n += std::abs(e[i]) <= 2 * s[i];
  return e.empty() ? 0.0 : 100.0 * n / e.size();
}
inline double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace pallet::bench
