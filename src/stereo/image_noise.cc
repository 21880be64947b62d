#include "pallet/stereo/image_noise.h"

#include <cstdint>
#include <vector>

namespace pallet {

NoiseModel EstimateNoise(const cv::Mat& left) {
  constexpr int kMinSamples = 64;
  constexpr float kQuantisationVariance = 1.0f / 12.0f;
  // The responses' magnitudes in histograms of kStep grey levels (the median read off them):
  // every other pixel of every other row is plenty.
  constexpr int kLevels = 256;
  constexpr float kStep = 0.25f;
  std::vector<uint32_t> histogram(static_cast<size_t>(NoiseModel::kBins) * kLevels, 0);
  for (int y = 1; y + 1 < left.rows; y += 2) {
    const float* up = left.ptr<float>(y - 1);
    const float* mid = left.ptr<float>(y);
    const float* down = left.ptr<float>(y + 1);
    for (int x = 1; x + 1 < left.cols; x += 2) {
      const float r = NoiseMaskResponse(up, mid, down, x);
      if (!std::isfinite(r)) continue;  // (a NaN in the image: no sample)
      const int bin =
          std::min(static_cast<int>(std::clamp(mid[x], 0.0f, 255.0f)) >> 4, NoiseModel::kBins - 1);
      const int level =
          static_cast<int>(std::min(std::abs(r) * (1.0f / kStep), static_cast<float>(kLevels - 1)));
      ++histogram[static_cast<size_t>(bin) * kLevels + static_cast<size_t>(level)];
    }
  }
  NoiseModel model;
  std::array<bool, NoiseModel::kBins> known{};
  for (int b = 0; b < NoiseModel::kBins; ++b) {
    const uint32_t* h = &histogram[static_cast<size_t>(b) * kLevels];
    uint32_t count = 0;
    for (int l = 0; l < kLevels; ++l) count += h[l];
    if (count < static_cast<uint32_t>(kMinSamples)) continue;
    uint32_t below = 0;
    int l = 0;
    while (l < kLevels - 1 && 2 * (below + h[l]) < count) below += h[l++];
    // The median inside its level, linearly.
    const float median =
        (static_cast<float>(l) + (0.5f * static_cast<float>(count) - static_cast<float>(below)) /
                                     static_cast<float>(std::max(h[l], 1U))) *
        kStep;
    const float sigma = median / kNoiseMaskMedianPerSigma;
    model.variance[static_cast<size_t>(b)] = std::max(sigma * sigma, kQuantisationVariance);
    known[static_cast<size_t>(b)] = true;
  }
  // Bins without samples take the nearest known one's (the darker one first).
  for (int b = 0; b < NoiseModel::kBins; ++b) {
    if (known[static_cast<size_t>(b)]) continue;
    float value = kQuantisationVariance;
    for (int d = 1; d < NoiseModel::kBins; ++d) {
      if (b - d >= 0 && known[static_cast<size_t>(b - d)]) {
        value = model.variance[static_cast<size_t>(b - d)];
        break;
      }
      if (b + d < NoiseModel::kBins && known[static_cast<size_t>(b + d)]) {
        value = model.variance[static_cast<size_t>(b + d)];
        break;
      }
    }
    model.variance[static_cast<size_t>(b)] = value;
  }
  return model;
}

}  // namespace pallet
