#pragma once

// Helpers of the locate stages, internal to the library (the stages themselves are declared in
// include/pallet/locate/).

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "pallet/locate/localizer.h"

namespace pallet::locate {

// The sub-sample offset, in [-0.5, 0.5], of a peak at `centre` from its two neighbours
// (the vertex of the parabola through the three values); 0 when they do not make a peak.
inline double ParabolaPeakOffset(double left, double centre, double right) {
  const double denominator = left - 2 * centre + right;
  if (!(denominator < 0)) return 0.0;
  return std::clamp(0.5 * (left - right) / denominator, -0.5, 0.5);
}

// A CV_32F image at (x, y), bilinear; the caller keeps (x, y) and (x + 1, y + 1) inside it.
inline float BilinearAt(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const float* r0 = image.ptr<float>(y0);
  const float* r1 = image.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

}  // namespace pallet::locate
