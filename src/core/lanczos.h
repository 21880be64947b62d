#pragma once

// Lanczos interpolation along an image row: the depth stage's tile planes and the rack beam's
// photometric plane sample the right image at sub-pixel columns with it.
#include <cmath>

#include <opencv2/core.hpp>

namespace pallet {

// Row `y` of a CV_32F image at x, by Lanczos interpolation (a = 3, six taps, normalised, from a
// table of 1/1024 px phases): its error depends far less on the sub-pixel phase than a cubic's,
// so the refined disparities are not drawn toward integers. The caller keeps 2 <= x < cols - 3.
struct LanczosTable {
  static constexpr int kPhases = 1024;
  LanczosTable() {
    for (int phase = 0; phase <= kPhases; ++phase) {
      const double t = static_cast<double>(phase) / kPhases;
      double sum = 0;
      for (int i = 0; i < 6; ++i) {
        const double u = (t - (i - 2)) * M_PI;
        const double w = std::abs(u) < 1e-9 ? 1.0 : 3.0 * std::sin(u) * std::sin(u / 3.0) / (u * u);
        weights[phase][i] = static_cast<float>(w);
        sum += w;
      }
      for (int i = 0; i < 6; ++i) weights[phase][i] = static_cast<float>(weights[phase][i] / sum);
    }
  }
  float weights[kPhases + 1][6];
};

inline float SampleRowLanczos3(const cv::Mat& image, float x, int y) {
  static const LanczosTable table;
  const int x0 = static_cast<int>(std::floor(x));
  const float* w = table.weights[static_cast<int>((x - x0) * LanczosTable::kPhases + 0.5f)];
  const float* p = image.ptr<float>(y) + x0 - 2;
  return w[0] * p[0] + w[1] * p[1] + w[2] * p[2] + w[3] * p[3] + w[4] * p[4] + w[5] * p[5];
}

}  // namespace pallet
