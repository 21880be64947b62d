#pragma once

// The image noise of a grey image, per grey level: what the depth stage's validation and the
// localizer's photo-consistency test compare a residual with.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include <opencv2/core.hpp>

namespace pallet {

// The image noise's variance as a function of the grey level (8-bit scale), estimated on the
// image itself (the depth stage's left work area, the localizer's window): in each bin of grey
// levels, the median magnitude of the response to a mask that cancels every linear and quadratic
// trend (Immerkaer's, 1 -2 1 / -2 4 -2 / 1 -2 1: six times the noise's standard deviation for
// white noise). The median keeps edges and texture out of it; where texture is fine it raises the
// estimate, which only makes a test against it more lenient where ZNCC already decides.
struct NoiseModel {
  static constexpr int kBins = 16;  // of 16 grey levels each
  std::array<float, kBins> variance{};
  float At(float grey) const {
    // (Clamped as a float first: a NaN or out-of-range level must not reach the cast.)
    const float level = std::isfinite(grey) ? std::clamp(grey, 0.0f, 255.0f) : 0.0f;
    return variance[static_cast<size_t>(std::min(static_cast<int>(level) >> 4, kBins - 1))];
  }
};

// `left` is CV_32F on the 8-bit scale.
NoiseModel EstimateNoise(const cv::Mat& left);

// Immerkaer's mask at column x of a CV_32F image's row `mid` between rows `up` and `down` (x at
// least 1 from the row's ends): the response whose median magnitude measures the noise.
inline float NoiseMaskResponse(const float* up, const float* mid, const float* down, int x) {
  return (up[x - 1] - 2 * up[x] + up[x + 1]) - 2 * (mid[x - 1] - 2 * mid[x] + mid[x + 1]) +
         (down[x - 1] - 2 * down[x] + down[x + 1]);
}

// The median magnitude of the mask's response per unit of the noise's standard deviation (for
// white noise the response is N(0, 36 s^2), whose magnitude has its median at 0.6745 * 6 s).
constexpr float kNoiseMaskMedianPerSigma = 0.6745f * 6.0f;

}  // namespace pallet
