// The depth stage's gradient SAD matcher: the x-gradient prefilter, running block sums per
// disparity, the winners with their uniqueness, texture and left-right checks.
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

namespace pallet::disparity_stages {

// One band of rows of MatchGradientSad: for every disparity index k, the sums over the block's
// rows of the absolute differences (span columns), and those differences for each of the
// block's rows (a ring of `block` rows), so a row that leaves the block is subtracted without
// being computed again.
struct SadBand {
  int num_d = 0, span = 0, width = 0, block = 0;
  std::vector<uint16_t> vertical;          // num_d x span
  std::vector<uint8_t> ring;               // block x num_d x span
  std::vector<uint16_t> costs;             // num_d x width: the block sums of the current row
  std::vector<uint16_t> doubled, scratch;  // span
  std::vector<uint16_t> best, second, best_k;
  // The right view's winners, indexed by x - k + num_d (the right pixel of left x at index k).
  std::vector<uint16_t> right_best, right_k;
  // The left image's |gradient| summed over the block's rows (span) and over the block (width).
  std::vector<uint16_t> texture_vertical, texture;
  // Per left pixel (width): the costs at its winner's index - 1 and + 1, its right pixel's winner.
  std::vector<uint16_t> before, after, right_of_winner;

  SadBand(int num_d_, int span_, int width_, int block_)
      : num_d(num_d_),
        span(span_),
        width(width_),
        block(block_),
        vertical(static_cast<size_t>(num_d) * span),
        ring(static_cast<size_t>(block) * num_d * span),
        costs(static_cast<size_t>(num_d) * width),
        doubled(span),
        scratch(span),
        best(width),
        second(width),
        best_k(width),
        right_best(width + num_d),
        right_k(width + num_d),
        texture_vertical(span),
        texture(width),
        before(width),
        after(width),
        right_of_winner(width) {}
};

// The texture's vertical sums: adds |g - flat| of row `in` and subtracts that of row `out` (either
// may be null).
PALLET_VECTOR_CLONES
void SlideTextureRows(const uint8_t* __restrict__ in, const uint8_t* __restrict__ out, int n,
                      uint8_t flat, uint16_t* __restrict__ sums) {
  if (in) {
    for (int c = 0; c < n; ++c) {
      sums[c] = static_cast<uint16_t>(sums[c] + (in[c] > flat ? in[c] - flat : flat - in[c]));
    }
  }
  if (out) {
    for (int c = 0; c < n; ++c) {
      sums[c] = static_cast<uint16_t>(sums[c] - (out[c] > flat ? out[c] - flat : flat - out[c]));
    }
  }
}

// sums[x] = vertical[x] + ... + vertical[x + block - 1] for x in [0, n).
PALLET_VECTOR_CLONES
void BoxRow(const uint16_t* __restrict__ vertical, int n, int block, uint16_t* __restrict__ sums) {
  for (int x = 0; x < n; ++x) sums[x] = vertical[x];
  for (int i = 1; i < block; ++i) {
    const uint16_t* __restrict__ shifted = vertical + i;
    for (int x = 0; x < n; ++x) sums[x] = static_cast<uint16_t>(sums[x] + shifted[x]);
  }
}

// Puts the absolute differences between left row `l` and right row `r` (at index k: r shifted by
// num_d - k) into ring slot `slot` and adds them to the vertical sums; with `replace`, the slot's
// old differences are subtracted first.
PALLET_VECTOR_CLONES
void SadPutRow(SadBand* band, const uint8_t* __restrict__ l, const uint8_t* r, int slot,
               bool replace) {
  const int span = band->span;
  for (int k = 0; k < band->num_d; ++k) {
    const uint8_t* __restrict__ rr = r + band->num_d - k;
    uint8_t* __restrict__ ad =
        &band->ring[(static_cast<size_t>(slot) * band->num_d + k) * static_cast<size_t>(span)];
    uint16_t* __restrict__ v = &band->vertical[static_cast<size_t>(k) * span];
    if (replace) {
      for (int c = 0; c < span; ++c) {
        const uint8_t a = l[c] > rr[c] ? l[c] - rr[c] : rr[c] - l[c];
        v[c] = static_cast<uint16_t>(v[c] - ad[c] + a);
        ad[c] = a;
      }
    } else {
      for (int c = 0; c < span; ++c) {
        const uint8_t a = l[c] > rr[c] ? l[c] - rr[c] : rr[c] - l[c];
        v[c] = static_cast<uint16_t>(v[c] + a);
        ad[c] = a;
      }
    }
  }
}

// The block sums of the current row at every disparity (the vertical sums boxed over `block`
// columns by doubling: sums of 1, 2, 4, 8 ... columns, added for the bits of `block`), the
// winner of each left pixel and of each right pixel, and each left pixel's best cost away from
// its winner's neighbours.
PALLET_VECTOR_CLONES
void SadRowWinners(SadBand* band) {
  const int width = band->width, span = band->span, num_d = band->num_d;
  std::fill(band->best.begin(), band->best.end(), UINT16_MAX);
  std::fill(band->second.begin(), band->second.end(), UINT16_MAX);
  std::fill(band->best_k.begin(), band->best_k.end(), 0);
  std::fill(band->right_best.begin(), band->right_best.end(), UINT16_MAX);
  std::fill(band->right_k.begin(), band->right_k.end(), 0);
  for (int k = 0; k < num_d; ++k) {
    const uint16_t* v = &band->vertical[static_cast<size_t>(k) * span];
    uint16_t* __restrict__ cost = &band->costs[static_cast<size_t>(k) * width];
    // window[x] holds the sum of `run` columns from x, valid for x + run <= span.
    const uint16_t* window = v;
    int run = 1, offset = 0;
    bool started = false;
    uint16_t* buffers[2] = {band->doubled.data(), band->scratch.data()};
    int next = 0;
    for (int bit = 1; bit <= band->block; bit <<= 1) {
      if (band->block & bit) {
        const uint16_t* __restrict__ w = window + offset;
        if (!started) {
          for (int x = 0; x < width; ++x) cost[x] = w[x];
          started = true;
        } else {
          for (int x = 0; x < width; ++x) cost[x] = static_cast<uint16_t>(cost[x] + w[x]);
        }
        offset += bit;
      }
      if ((bit << 1) > band->block) break;
      uint16_t* __restrict__ wider = buffers[next];
      next ^= 1;
      const int valid = span - 2 * run + 1;
      for (int x = 0; x < valid; ++x) wider[x] = static_cast<uint16_t>(window[x] + window[x + run]);
      window = wider;
      run *= 2;
    }
    uint16_t* __restrict__ b = band->best.data();
    uint16_t* __restrict__ bk = band->best_k.data();
    uint16_t* __restrict__ rb = band->right_best.data() + num_d - k;
    uint16_t* __restrict__ rk = band->right_k.data() + num_d - k;
    const uint16_t kk = static_cast<uint16_t>(k);
    for (int x = 0; x < width; ++x) {
      const uint16_t c = cost[x];
      const bool better = c < b[x];
      b[x] = better ? c : b[x];
      bk[x] = better ? kk : bk[x];
    }
    for (int x = 0; x < width; ++x) {
      const uint16_t c = cost[x];
      const bool better = c < rb[x];
      rb[x] = better ? c : rb[x];
      rk[x] = better ? kk : rk[x];
    }
  }
  for (int k = 0; k < num_d; ++k) {
    const uint16_t* __restrict__ cost = &band->costs[static_cast<size_t>(k) * width];
    const uint16_t* __restrict__ bk = band->best_k.data();
    uint16_t* __restrict__ s = band->second.data();
    // |best_k - k| > 1 as one unsigned 16-bit comparison and a mask (so the loop vectorises).
    const uint16_t k_minus_one = static_cast<uint16_t>(k - 1);
    for (int x = 0; x < width; ++x) {
      const uint16_t from_neighbour = static_cast<uint16_t>(bk[x] - k_minus_one);
      const uint16_t neighbour = static_cast<uint16_t>(-static_cast<int16_t>(from_neighbour <= 2));
      const uint16_t candidate = static_cast<uint16_t>(cost[x] | neighbour);  // all ones: none
      s[x] = s[x] < candidate ? s[x] : candidate;
    }
  }
}

// A row's disparities from its winners (SadRowWinners, the texture sums and the gathered costs
// beside each winner): winner takes all where the block reaches into the strip, the winner is
// not at the range's ends, the block has texture (its mean |gradient| at least
// GradientSadOptions::min_texture_sobel_per_px), the second best is `uniqueness` times worse and
// the right pixel's winner agrees within max_left_right; then a parabola through the three costs.
// NaN and 0 elsewhere. Branch-free, so the loop vectorises.
PALLET_VECTOR_CLONES
void SadRowResult(const SadBand& band, int first_reaching, int min_d, float per_pixel,
                  float min_texture, float uniqueness, int max_left_right,
                  float* __restrict__ d_out, uint8_t* __restrict__ v_out) {
  const int width = band.width, num_d = band.num_d;
  const uint16_t* __restrict__ best = band.best.data();
  const uint16_t* __restrict__ second = band.second.data();
  const uint16_t* __restrict__ best_k = band.best_k.data();
  const uint16_t* __restrict__ before = band.before.data();
  const uint16_t* __restrict__ after = band.after.data();
  const uint16_t* __restrict__ right_k = band.right_of_winner.data();
  const uint16_t* __restrict__ texture = band.texture.data();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < width; ++x) {
    const int k = best_k[x];
    const int agreement = right_k[x] - k;
    const int ok = (x >= first_reaching) & (k > 0) & (k < num_d - 1) &
                   (static_cast<float>(texture[x]) * per_pixel >= min_texture) &
                   (second[x] >= best[x] * uniqueness) & (agreement <= max_left_right) &
                   (agreement >= -max_left_right);
    const float a = before[x], c = best[x], e = after[x];
    const float denominator = a - 2 * c + e;
    const bool curved = denominator > 0;
    // Divided for every pixel (by 1 where flat), then chosen: a division no branch guards.
    const float ratio = 0.5f * (a - e) / (curved ? denominator : 1.0f);
    const float offset = curved ? ratio : 0.0f;
    const float value = static_cast<float>(min_d + k) + std::clamp(offset, -0.5f, 0.5f);
    d_out[x] = ok ? value : nan;
    v_out[x] = static_cast<uint8_t>(-ok);
  }
}

// Row of grey levels rounded to 8 bits (half to even, saturated; NaN to 0), as convertTo to
// CV_8U rounds.
PALLET_VECTOR_CLONES
void RoundRow(const float* __restrict__ in, int n, float scale, uint8_t* __restrict__ out) {
  for (int x = 0; x < n; ++x) {
    const float clamped = std::min(255.0f, std::max(0.0f, in[x] * scale));  // NaN: 0
    out[x] = static_cast<uint8_t>(static_cast<int32_t>(std::nearbyint(clamped)));
  }
}

// The prefilter's row: the x gradient of the 3x3 Sobel kernel on rows up, mid, down (the row's
// end columns replicated), clamped to +-cap and offset by cap + 1. `smooth` holds n + 2 values.
PALLET_VECTOR_CLONES
void SobelRow(const uint8_t* __restrict__ up, const uint8_t* __restrict__ mid,
              const uint8_t* __restrict__ down, int n, int cap, int16_t* __restrict__ smooth,
              uint8_t* __restrict__ out) {
  for (int x = 0; x < n; ++x) smooth[x + 1] = static_cast<int16_t>(up[x] + 2 * mid[x] + down[x]);
  smooth[0] = smooth[1];
  smooth[n + 1] = smooth[n];
  const int16_t low = static_cast<int16_t>(-cap), high = static_cast<int16_t>(cap);
  for (int x = 0; x < n; ++x) {
    const int16_t g = static_cast<int16_t>(smooth[x + 2] - smooth[x]);
    out[x] = static_cast<uint8_t>(std::min(high, std::max(low, g)) + cap + 1);
  }
}

// MatchGradientSad's prefilter of a strip (CV_32F, grey levels times `scale` on the 8-bit scale):
// the x gradient of its 8-bit grey levels (the 3x3 Sobel response, the strip's border
// replicated), clamped to +-cap and offset to 1 .. 2 cap + 1, framed by `frame` (top, bottom,
// left, right) of cap + 1, a zero gradient. One pass, three rounded rows at a time.
cv::Mat GradientPrefilter(const cv::Mat& strip, double scale, int cap, const cv::Vec4i& frame) {
  const int rows = strip.rows, cols = strip.cols;
  const uint8_t flat = static_cast<uint8_t>(cap + 1);
  cv::Mat padded(rows + frame[0] + frame[1], cols + frame[2] + frame[3], CV_8U);
  padded.rowRange(0, frame[0]).setTo(flat);
  padded.rowRange(frame[0] + rows, padded.rows).setTo(flat);
  std::vector<uint8_t> grey(3 * static_cast<size_t>(cols));
  std::vector<int16_t> smooth(static_cast<size_t>(cols) + 2);
  auto grey_row = [&](int y) { return &grey[static_cast<size_t>(y % 3) * cols]; };
  const float s = static_cast<float>(scale);
  RoundRow(strip.ptr<float>(0), cols, s, grey_row(0));
  if (rows > 1) RoundRow(strip.ptr<float>(1), cols, s, grey_row(1));
  for (int y = 0; y < rows; ++y) {
    uint8_t* out = padded.ptr<uint8_t>(frame[0] + y);
    std::fill(out, out + frame[2], flat);
    std::fill(out + frame[2] + cols, out + padded.cols, flat);
    SobelRow(grey_row(std::max(y - 1, 0)), grey_row(y), grey_row(std::min(y + 1, rows - 1)), cols,
             cap, smooth.data(), out + frame[2]);
    // Row y - 1's slot, no longer read, takes row y + 2.
    if (y + 2 < rows) RoundRow(strip.ptr<float>(y + 2), cols, s, grey_row(y + 2));
  }
  return padded;
}

// Block matching by sums of absolute differences of x gradients (clamped like StereoBM's
// prefilter) over the disparities [min_d, min_d + num_d) only: winner takes all with a
// uniqueness ratio, a left-right check and a parabola through the three costs around the
// winner. `left` and `right` are strips (CV_32F; `scale` takes their grey levels to the 8-bit
// scale) and `out` the region of the strip to match; returns disparities (CV_32F, NaN where
// invalid) of out's size. The disparity is the outer loop of the kernels above, and the range
// need not be a multiple of 16 as StereoBM's is.
void MatchGradientSad(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                      double scale, int min_d, int num_d, const cv::Rect& out, cv::Mat* disparity,
                      cv::Mat* valid) {
  constexpr int kCap = 31;
  constexpr uint8_t kFlat = kCap + 1;  // a zero gradient
  const int r = o.block_size_px / 2;
  const int block = 2 * r + 1;
  // x gradients, clamped and offset to 1 .. 2 kCap + 1, padded so that every block at every
  // disparity reads inside: the left one by r all round, the right one by r and, on the left,
  // by the largest disparity too. Padding is a zero gradient.
  const int width = out.width;
  const int span = width + 2 * r;  // the columns of the vertical sums: out's and a block's reach
  // The two images side by side.
  cv::Mat gl, gr;
  SideBySide(
      [&] {
        gl = GradientPrefilter(left, scale, kCap, {r, r, r, r});
      },
      [&] {
        gr = GradientPrefilter(right, scale, kCap, {r, r, min_d + num_d + r, r});
      });
  disparity->create(out.size(), CV_32F);
  valid->create(out.size(), CV_8U);
  const float uniqueness = 1.0f + o.uniqueness_ratio_percent / 100.0f;
  // The texture: the block's mean |gradient| (prefilter units), from its sum.
  const float min_texture = static_cast<float>(o.gradient_sad.min_texture_sobel_per_px);
  const float per_pixel = static_cast<float>(1.0 / (block * block));
  const int max_left_right = o.left_right_max_diff_px;
  // The first column whose block at the largest disparity lies in the strip.
  const int first_reaching = r + min_d + num_d - 1 - out.x;
  const int bands = std::max(1, std::min(cv::getNumThreads(), out.height / 32));
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
    SadBand sad(num_d, span, width, block);
    for (int b = range.start; b < range.end; ++b) {
      const int y_begin = out.height * b / bands, y_end = out.height * (b + 1) / bands;
      std::fill(sad.vertical.begin(), sad.vertical.end(), 0);
      std::fill(sad.texture_vertical.begin(), sad.texture_vertical.end(), 0);
      // Padded row out.y + y is the top row of output row y's block.
      auto left_row = [&](int p) { return gl.ptr<uint8_t>(p) + out.x; };
      auto right_row = [&](int p) { return gr.ptr<uint8_t>(p) + out.x; };
      for (int i = 0; i < block; ++i) {
        const int p = out.y + y_begin + i;
        SadPutRow(&sad, left_row(p), right_row(p), i, false);
        SlideTextureRows(left_row(p), nullptr, span, kFlat, sad.texture_vertical.data());
      }
      for (int y = y_begin; y < y_end; ++y) {
        SadRowWinners(&sad);
        float* d_out = disparity->ptr<float>(y);
        uint8_t* v_out = valid->ptr<uint8_t>(y);
        BoxRow(sad.texture_vertical.data(), width, block, sad.texture.data());
        // The costs beside each winner and its right pixel's winner, gathered (at an index kept
        // inside the range), then every pixel's verdict at once.
        for (int x = 0; x < width; ++x) {
          const int k = sad.best_k[x];
          const int inner = std::clamp(k, 1, num_d - 2);
          sad.before[x] = sad.costs[static_cast<size_t>(inner - 1) * width + x];
          sad.after[x] = sad.costs[static_cast<size_t>(inner + 1) * width + x];
          sad.right_of_winner[x] = sad.right_k[x - k + num_d];
        }
        SadRowResult(sad, first_reaching, min_d, per_pixel, min_texture, uniqueness, max_left_right,
                     d_out, v_out);
        // Slide the block down a row: the incoming row takes the leaving row's slot.
        if (y + 1 < y_end) {
          const int p = out.y + y + block;
          SadPutRow(&sad, left_row(p), right_row(p), (y - y_begin) % block, true);
          SlideTextureRows(left_row(p), left_row(out.y + y), span, kFlat,
                           sad.texture_vertical.data());
        }
      }
    }
  });
}

}  // namespace pallet::disparity_stages
