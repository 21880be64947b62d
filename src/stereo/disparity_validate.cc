// The depth stage's validation (the windows through the disparity: ZNCC or agreement within the
// images' noise, the coarse level's agreement), the cleaning of matches (speckles, range) and the
// window's grey statistics.
#include "disparity_stages.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/side_by_side.h"
#include "../core/vector_clones.h"
#include "../core/window_agreement.h"
#include "speckle_filter.h"

namespace pallet::disparity_stages {

// Row y of the right image sampled at (x - d(x, y), y) for every pixel x of the work area's row,
// by linear interpolation along the row (rectified rows are epipolar lines); no shift where d is
// NaN, the row's end pixel beyond its ends.
PALLET_VECTOR_CLONES
void WarpRightRow(const WorkArea& a, const float* __restrict__ d, int y,
                  float* __restrict__ warped) {
  const int last = a.right.cols - 1, n = a.left.cols;
  const float* __restrict__ r = a.right.ptr<float>(a.work.y + y);
  const float x_offset = static_cast<float>(a.work.x), x_max = static_cast<float>(last);
  for (int x = 0; x < n; ++x) {
    const float shift = d[x] == d[x] ? d[x] : 0.0f;  // NaN: no shift
    const float xr = std::min(std::max(x_offset + static_cast<float>(x) - shift, 0.0f), x_max);
    const int i0 = static_cast<int>(xr);  // xr >= 0: truncation is floor
    const int i1 = std::min(i0 + 1, last);
    const float t = xr - static_cast<float>(i0);
    warped[x] = (1.0f - t) * r[i0] + t * r[i1];
  }
}

// The six per-pixel products of Validate for one row, each into its own plane p0 .. p5: with the
// mask m (1 where valid, else 0), m, m l, m w, m l^2, m w^2, m l w.
PALLET_VECTOR_CLONES
void WindowProducts(const float* __restrict__ m, const float* __restrict__ l,
                    const float* __restrict__ w, int n, float* __restrict__ p0,
                    float* __restrict__ p1, float* __restrict__ p2, float* __restrict__ p3,
                    float* __restrict__ p4, float* __restrict__ p5) {
  for (int x = 0; x < n; ++x) {
    const float mask = m[x], ml = mask * l[x], mw = mask * w[x];
    p0[x] = mask;
    p1[x] = ml;
    p2[x] = mw;
    p3[x] = ml * l[x];
    p4[x] = mw * w[x];
    p5[x] = ml * w[x];
  }
}

// The running sums over the window's rows: sum[x] += in[x] - out[x] (either may be null: a row
// entering or leaving alone), and their float copy.
PALLET_VECTOR_CLONES
void SlideRows(const float* __restrict__ in, const float* __restrict__ out, int n,
               double* __restrict__ sum, float* __restrict__ copy) {
  if (in && out) {
    for (int x = 0; x < n; ++x) sum[x] += static_cast<double>(in[x]) - static_cast<double>(out[x]);
  } else if (in) {
    for (int x = 0; x < n; ++x) sum[x] += static_cast<double>(in[x]);
  } else if (out) {
    for (int x = 0; x < n; ++x) sum[x] -= static_cast<double>(out[x]);
  }
  for (int x = 0; x < n; ++x) copy[x] = static_cast<float>(sum[x]);
}

// sum[x] = in[x] + ... + in[x + kSize - 1], for x in [0, n): each sum in a register.
template <int kSize>
__attribute__((always_inline)) inline void SumRunsOf(const float* __restrict__ in, int n,
                                                     float* __restrict__ sum) {
  for (int x = 0; x < n; ++x) {
    float s = in[x];
#pragma GCC unroll 16
    for (int i = 1; i < kSize; ++i) s += in[x + i];
    sum[x] = s;
  }
}

// The same for any size (the usual refine windows unrolled).
PALLET_VECTOR_CLONES
void SumRuns(const float* __restrict__ in, int size, int n, float* __restrict__ sum) {
  switch (size) {
    case 5:
      return SumRunsOf<5>(in, n, sum);
    case 7:
      return SumRunsOf<7>(in, n, sum);
    case 9:
      return SumRunsOf<9>(in, n, sum);
    case 11:
      return SumRunsOf<11>(in, n, sum);
    default:
      break;
  }
  for (int x = 0; x < n; ++x) sum[x] = in[x];
  for (int i = 1; i < size; ++i) {
    const float* __restrict__ shifted = in + i;
    for (int x = 0; x < n; ++x) sum[x] += shifted[x];
  }
}

// A row of the search window's output: the disparity where valid, else NaN, and the validity.
PALLET_VECTOR_CLONES
void WindowRow(const float* __restrict__ d, const uint8_t* __restrict__ v, int n,
               float* __restrict__ out_d, uint8_t* __restrict__ out_v) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < n; ++x) {
    out_d[x] = v[x] ? d[x] : nan;
    out_v[x] = v[x];
  }
}

// Keeps the valid pixels of `keep` (a rectangle of the work area: only those are decided) whose
// window matches at their disparity: ZNCC over the valid pixels of the refine window, from six
// masked products summed over the window (by rows, then along the row); writes `keep`'s part to
// the map (NaN where invalid). `keep`'s rows are done in two bands side by side; each band reads
// the window's reach of rows beyond it.
// A window whose ZNCC is below min_zncc is kept still when the two images agree within their
// noise (NoiseModel): the left window's variance left unexplained by the warped right one at most
// max_noise_residual_ratio times the pair's noise variance, and each window's variance at least
// min_noise_signal_ratio times its noise variance (a flat void has none beyond its noise): low
// contrast lowers ZNCC without making the match wrong.
void Validate(const DisparityOptions& o, const WorkArea& area, const cv::Mat& disparity,
              const cv::Rect& keep, const NoiseModel& noise, const cv::Mat& coarse, cv::Mat* valid,
              DisparityMap* map) {
  cv::Mat mask;  // 1 where valid on entry
  valid->convertTo(mask, CV_32F, 1.0 / 255.0);
  // Fresh images (a caller may still hold the last call's).
  map->valid = cv::Mat(keep.size(), CV_8U);
  map->disparity_px = cv::Mat(keep.size(), CV_32F);
  const int size = o.refine_window_px, reach = size / 2;
  const int rows = valid->rows, cols = valid->cols;
  const int bands = keep.height >= 64 ? 2 : 1;
  const float min_var = static_cast<float>(o.min_window_stddev * o.min_window_stddev);
  const float min_zncc = static_cast<float>(o.min_zncc);
  const float min_signal = static_cast<float>(o.min_noise_signal_ratio);
  // The residual of a correct match holds both images' noise: twice the variance.
  const float max_residual = static_cast<float>(2.0 * o.max_noise_residual_ratio);
  const bool has_coarse = !coarse.empty();
  const bool has_noise = o.noise_consistent_validation;
  const float coarse_agreement = static_cast<float>(o.coarse_agreement_px);
  constexpr int kPlanes = 6;
  // Columns summed over rows: those of `keep` and the window's reach, with zeros beyond the
  // work area (padded by reach on both sides).
  const int c0 = keep.x - reach, padded = keep.width + 2 * reach;
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
    // The products of the rows in the running sums and of the row entering them.
    std::vector<float> ring(static_cast<size_t>(size + 1) * kPlanes * cols), warped(cols);
    std::vector<double> running(static_cast<size_t>(kPlanes) * cols);
    std::vector<float> column(static_cast<size_t>(kPlanes) * padded, 0.0f);
    std::vector<float> box(static_cast<size_t>(kPlanes) * keep.width);
    for (int band = range.start; band < range.end; ++band) {
      const int y0 = keep.y + keep.height * band / bands;
      const int y1 = keep.y + keep.height * (band + 1) / bands;
      auto slot = [&](int y) {
        return &ring[static_cast<size_t>(y % (size + 1)) * kPlanes * cols];
      };
      // Columns of the running sums copied to `column` (its padding stays 0).
      const int x_begin = std::max(0, c0), x_end = std::min(cols, c0 + padded);
      std::fill(running.begin(), running.end(), 0.0);
      int first_in = std::max(0, y0 - reach), end_in = first_in;  // rows [first_in, end_in) summed
      auto slide = [&](const float* in, const float* out) {
        for (int c = 0; c < kPlanes; ++c) {
          SlideRows(in ? in + c * cols + x_begin : nullptr,
                    out ? out + c * cols + x_begin : nullptr, x_end - x_begin,
                    &running[static_cast<size_t>(c) * cols + x_begin],
                    &column[static_cast<size_t>(c) * padded + (x_begin - c0)]);
        }
      };
      for (int y = y0; y < y1; ++y) {
        const int r0 = std::max(0, y - reach), r1 = std::min(rows, y + reach + 1);
        for (; end_in < r1; ++end_in) {
          float* in = slot(end_in);
          WarpRightRow(area, disparity.ptr<float>(end_in), end_in, warped.data());
          WindowProducts(mask.ptr<float>(end_in), area.left.ptr<float>(end_in), warped.data(), cols,
                         in, in + cols, in + 2 * cols, in + 3 * cols, in + 4 * cols, in + 5 * cols);
          const bool leaving = first_in < r0;
          slide(in, leaving ? slot(first_in) : nullptr);
          if (leaving) ++first_in;
        }
        for (; first_in < r0; ++first_in) slide(nullptr, slot(first_in));
        for (int c = 0; c < kPlanes; ++c) {
          SumRuns(&column[static_cast<size_t>(c) * padded], size, keep.width,
                  &box[static_cast<size_t>(c) * keep.width]);
        }
        uint8_t* v = valid->ptr<uint8_t>(y) + keep.x;
        const float* d_row = disparity.ptr<float>(y) + keep.x;
        const float* coarse_row = has_coarse ? coarse.ptr<float>(y) + keep.x : nullptr;
        for (int x = 0; x < keep.width; ++x) {
          if (!v[x]) continue;
          const float n = box[x], inverse = 1.0f / (n + 1e-6f);
          const float mean_l = box[keep.width + x] * inverse;
          const float mean_w = box[2 * keep.width + x] * inverse;
          const float var_l = box[3 * keep.width + x] * inverse - mean_l * mean_l;
          const float var_w = box[4 * keep.width + x] * inverse - mean_w * mean_w;
          const float cov = box[5 * keep.width + x] * inverse - mean_l * mean_w;
          const bool enough = n >= o.arm_min_samples;
          const bool textured = var_l > min_var && var_w > min_var && enough;
          if (textured && internal::Zncc(var_l, var_w, cov) >= min_zncc) continue;
          // Without the noise model, "not flat" is the texture check alone.
          const float s2 = has_noise ? noise.At(mean_l) : 0.0f;
          const bool signal_l = has_noise ? var_l >= min_signal * s2 : textured;
          const float unexplained =
              internal::UnexplainedVariance(var_l, std::max(var_w, 1e-6f), cov);
          const bool consistent = has_noise && enough && cov > 0.0f && signal_l &&
                                  var_w >= min_signal * s2 && unexplained <= max_residual * s2;
          // The coarse level validated its own disparity on windows four times as large.
          // (Not a flat void, such as the shadow along a pocket's edge, which it may have
          // fattened into.)
          const bool coarse_agrees =
              has_coarse && signal_l && std::abs(d_row[x] - coarse_row[x]) <= coarse_agreement;
          if (!consistent && !coarse_agrees) v[x] = 0;
        }
        WindowRow(disparity.ptr<float>(y) + keep.x, v, keep.width,
                  map->disparity_px.ptr<float>(y - keep.y), map->valid.ptr<uint8_t>(y - keep.y));
      }
    }
  });
}

// Keeps the pixels of `keep` (0 or 255) that lie in [lowest, highest]: the rest invalid (and NaN).
PALLET_VECTOR_CLONES
void KeepInRange(const uint8_t* __restrict__ keep, int n, float lowest, float highest,
                 float* __restrict__ d, uint8_t* __restrict__ v) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < n; ++x) {
    const float value = d[x];
    // Invalid pixels are NaN, which no comparison keeps; 0/1 in ints and a mask, so the loop
    // vectorises.
    const int inside = (value >= lowest) & (value <= highest) & (keep[x] >> 7);
    v[x] = static_cast<uint8_t>(v[x] & -inside);
    d[x] = inside ? value : nan;
  }
}

// Cleans the matcher's output: with `speckles`, removes the connected regions of at most
// speckle_window_px valid pixels whose neighbours differ by at most the kGradientSad matcher's
// speckle_range_px, compared in
// 1/16 px as StereoBM's filter and cv::filterSpeckles compare (with 1/16 px that also takes out
// slanted surfaces such as the pockets' side walls, whose pixels would otherwise pull the face's
// tile planes at the pockets' edges); and every disparity outside [lowest, highest]. The two
// halves of the rows are done side by side; a region that crosses the middle counts as two.
void CleanMatches(const DisparityOptions& o, bool speckles, float lowest, float highest,
                  cv::Mat* disparity, cv::Mat* valid) {
  speckles = speckles && o.speckle_window_px > 0;
  const int range = static_cast<int>(std::lround(16.0 * o.gradient_sad.speckle_range_px));
  const int halves = disparity->rows >= 64 ? 2 : 1;
  cv::parallel_for_(cv::Range(0, halves), [&](const cv::Range& span) {
    for (int half = span.start; half < span.end; ++half) {
      const int y0 = disparity->rows * half / halves, y1 = disparity->rows * (half + 1) / halves;
      const cv::Rect rows(0, y0, disparity->cols, y1 - y0);
      cv::Mat keep(rows.size(), CV_8U, cv::Scalar(255));
      if (speckles) {
        detail::LabelSpeckles((*disparity)(rows), (*valid)(rows), o.speckle_window_px, range,
                              &keep);
      }
      for (int y = 0; y < rows.height; ++y) {
        KeepInRange(keep.ptr<uint8_t>(y), rows.width, lowest, highest,
                    disparity->ptr<float>(y0 + y), valid->ptr<uint8_t>(y0 + y));
      }
    }
  });
}

// Eight floats as one value (GCC's and Clang's vector extension): the compiler does not
// vectorise a float maximum or sum over a loop itself (that would reorder the operations).
typedef float Float8 __attribute__((vector_size(32)));

// One row's part of GreyStats, in eight lanes each: lanes[0..7] the maxima, [8..15] the sums,
// [16..23] the sums of squares, which the row adds to.
PALLET_VECTOR_CLONES
void AddRowStats(const float* __restrict__ p, int n, float* __restrict__ lanes) {
  Float8 top, sum, sum_sq;
  std::memcpy(&top, lanes, sizeof(Float8));
  std::memcpy(&sum, lanes + 8, sizeof(Float8));
  std::memcpy(&sum_sq, lanes + 16, sizeof(Float8));
  const int whole = n / 8 * 8;
  for (int x = 0; x < whole; x += 8) {
    Float8 v;
    std::memcpy(&v, p + x, sizeof(Float8));
    top = top < v ? v : top;
    sum += v;
    sum_sq += v * v;
  }
  for (int x = whole; x < n; ++x) {
    top[0] = top[0] < p[x] ? p[x] : top[0];
    sum[0] += p[x];
    sum_sq[0] += p[x] * p[x];
  }
  std::memcpy(lanes, &top, sizeof(Float8));
  std::memcpy(lanes + 8, &sum, sizeof(Float8));
  std::memcpy(lanes + 16, &sum_sq, sizeof(Float8));
}

GreyStats Stats(const cv::Mat& image) {
  double top = -std::numeric_limits<double>::infinity(), sum = 0, sum_sq = 0;
  for (int y = 0; y < image.rows; ++y) {
    // A row's sums in float (at most a few thousand grey levels of 16 bits), the image's in double.
    float lanes[24];
    std::fill(lanes, lanes + 8, -std::numeric_limits<float>::infinity());
    std::fill(lanes + 8, lanes + 24, 0.0f);
    AddRowStats(image.ptr<float>(y), image.cols, lanes);
    for (int i = 0; i < 8; ++i) {
      top = std::max(top, static_cast<double>(lanes[i]));
      sum += lanes[8 + i];
      sum_sq += lanes[16 + i];
    }
  }
  GreyStats stats;
  const double n = static_cast<double>(image.total());
  stats.max = top;
  stats.mean = sum / n;
  stats.stddev = std::sqrt(std::max(0.0, sum_sq / n - stats.mean * stats.mean));
  return stats;
}

}  // namespace pallet::disparity_stages
