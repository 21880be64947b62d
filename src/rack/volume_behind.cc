// The volume check's second look at unmeasured lines of sight: is the surface a pixel sees
// clearly behind the box, wherever exactly? A comparison of the best match beyond the box with
// the best in front of its far end, not a disparity.
#include "volume_behind.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace pallet::volume_internal {
namespace {

// The cost of a gradient read outside the image: never the best match.
constexpr float kOutside = 1000.0f;

void Gradients(const cv::Mat& band, cv::Mat* gx, cv::Mat* gy) {
  cv::Sobel(band, *gx, CV_32F, 1, 0, 1, 0.5);
  cv::Sobel(band, *gy, CV_32F, 0, 1, 1, 0.5);
}

}  // namespace

cv::Mat ClearlyBehind(const BehindTest& t, const cv::Mat& left, const cv::Mat& right,
                      const cv::Range& rows, const cv::Rect& roi, const cv::Mat& leave_px,
                      const cv::Mat& test, int min_disparity_px, int max_disparity_px) {
  cv::Mat behind(roi.size(), CV_8U, cv::Scalar(0));
  const int r = t.block_px / 2;
  const int ya = std::max(rows.start, roi.y - r), yb = std::min(rows.end, roi.br().y + r);
  if (roi.area() == 0 || yb <= ya || max_disparity_px < min_disparity_px) return behind;
  // The block's rows beyond the filled ones repeat the last filled row.
  const int top = ya - (roi.y - r), bottom = roi.br().y + r - yb;
  cv::Mat lx, ly, rx, ry;
  Gradients(left.rowRange(ya, yb), &lx, &ly);
  Gradients(right.rowRange(ya, yb), &rx, &ry);
  const int pad = r + 1, right_pad = std::max(0, max_disparity_px) + r + 1;
  for (cv::Mat* g : {&lx, &ly}) {
    cv::copyMakeBorder(*g, *g, top, bottom, pad, pad, cv::BORDER_REPLICATE);
  }
  for (cv::Mat* g : {&rx, &ry}) {
    cv::copyMakeBorder(*g, *g, top, bottom, 0, 0, cv::BORDER_REPLICATE);
    cv::copyMakeBorder(*g, *g, 0, 0, right_pad, pad, cv::BORDER_CONSTANT, cv::Scalar(kOutside));
  }
  const cv::Size block(t.block_px, t.block_px);
  const cv::Rect region(roi.x - r + pad, 0, roi.width + 2 * r, roi.height + 2 * r);
  const cv::Rect inner(r, r, roi.width, roi.height);
  const cv::Mat left_x = lx(region), left_y = ly(region);
  // The block's texture (its mean gradient) and the noise at its grey level.
  cv::Mat texture, mean_grey;
  cv::boxFilter(cv::abs(left_x) + cv::abs(left_y), texture, CV_32F, block);
  texture = texture(inner).clone();
  cv::boxFilter(left(roi), mean_grey, CV_32F, block);

  const float inf = std::numeric_limits<float>::infinity();
  cv::Mat best_behind(roi.size(), CV_32F, cv::Scalar(inf));
  cv::Mat best_front(roi.size(), CV_32F, cv::Scalar(inf));
  const float margin = static_cast<float>(t.margin_px);
  // Stripes of rows side by side, each with the block's rows beyond it.
  constexpr int kStripeRows = 16;
  const int stripes = (roi.height + kStripeRows - 1) / kStripeRows;
  cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range& range) {
    cv::Mat dx, dy, cost;
    for (int stripe = range.start; stripe < range.end; ++stripe) {
      const int y0 = stripe * kStripeRows, y1 = std::min(roi.height, y0 + kStripeRows);
      if (cv::countNonZero(test.rowRange(y0, y1)) == 0) continue;
      // Region rows y0 .. y1 + 2r hold the blocks of roi rows y0 .. y1.
      const cv::Rect rows_of(0, y0, region.width, y1 - y0 + 2 * r);
      const cv::Mat lx_s = left_x(rows_of), ly_s = left_y(rows_of);
      for (int d = std::max(0, min_disparity_px); d <= max_disparity_px; ++d) {
        const cv::Rect shifted(roi.x - r - d + right_pad, y0, region.width, rows_of.height);
        cv::absdiff(lx_s, rx(shifted), dx);
        cv::absdiff(ly_s, ry(shifted), dy);
        cv::boxFilter(dx + dy, cost, CV_32F, block, cv::Point(-1, -1), false);
        const float fd = static_cast<float>(d);
        for (int y = y0; y < y1; ++y) {
          const float* c = cost.ptr<float>(y - y0 + r) + r;
          const float* leave = leave_px.ptr<float>(y);
          float* bb = best_behind.ptr<float>(y);
          float* bf = best_front.ptr<float>(y);
          for (int x = 0; x < roi.width; ++x) {
            if (fd <= leave[x] - margin) {
              bb[x] = std::min(bb[x], c[x]);
            } else if (fd >= leave[x] + margin) {
              bf[x] = std::min(bf[x], c[x]);
            }
          }
        }
      }
    }
  });
  const float ratio = static_cast<float>(t.cost_ratio);
  const float min_texture = static_cast<float>(t.min_gradient_grey);
  const float texture_noise = static_cast<float>(t.min_texture_noise);
  const float separation_noise =
      static_cast<float>(t.min_separation_noise * std::sqrt(static_cast<double>(block.area())));
  for (int y = 0; y < roi.height; ++y) {
    const uint8_t* want = test.ptr<uint8_t>(y);
    const float* tex = texture.ptr<float>(y);
    const float* grey = mean_grey.ptr<float>(y);
    const float* bb = best_behind.ptr<float>(y);
    const float* bf = best_front.ptr<float>(y);
    uint8_t* out = behind.ptr<uint8_t>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (!want[x] || !std::isfinite(bb[x])) continue;
      const float sigma = std::sqrt(t.noise.At(grey[x]));
      const bool textured = tex[x] >= min_texture && tex[x] >= texture_noise * sigma;
      const bool separated = bb[x] < ratio * bf[x] && bf[x] - bb[x] >= separation_noise * sigma;
      out[x] = textured && separated ? 255 : 0;
    }
  }
  return behind;
}

cv::Mat NoMatchInside(const InsideMatchTest& t, const cv::Mat& left, const cv::Mat& right,
                      const cv::Range& rows, const cv::Rect& roi, const cv::Mat& enter_px,
                      const cv::Mat& leave_px, const cv::Mat& test) {
  cv::Mat none(roi.size(), CV_8U, cv::Scalar(0));
  const int r = t.block_px / 2;
  const int n = t.block_px * t.block_px;
  const float margin = static_cast<float>(t.margin_px);
  const float texture_noise = static_cast<float>(t.min_texture_noise);
  const float min_spread = static_cast<float>(t.min_spread_grey);
  std::vector<float> block(n);
  for (int y = 0; y < roi.height; ++y) {
    const int cy = roi.y + y;
    // The block's rows must all be filled.
    if (cy - r < rows.start || cy + r >= rows.end) continue;
    const uint8_t* want = test.ptr<uint8_t>(y);
    const float* enter = enter_px.ptr<float>(y);
    const float* leave = leave_px.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      const int cx = roi.x + x;
      if (!want[x] || !std::isfinite(enter[x]) || !std::isfinite(leave[x])) continue;
      if (cx - r < 0 || cx + r >= left.cols) continue;
      // The left block, less its mean.
      double sum = 0;
      for (int dy = -r, k = 0; dy <= r; ++dy) {
        const float* row = left.ptr<float>(cy + dy);
        for (int dx = -r; dx <= r; ++dx, ++k) {
          block[k] = row[cx + dx];
          sum += block[k];
        }
      }
      const float mean = static_cast<float>(sum / n);
      double power = 0;
      for (float& v : block) {
        v -= mean;
        power += static_cast<double>(v) * v;
      }
      const float spread = static_cast<float>(std::sqrt(power / n));
      const float sigma = std::sqrt(t.noise.At(mean));
      if (!(spread >= min_spread && spread >= texture_noise * sigma)) continue;
      const int d0 = std::max(0, static_cast<int>(std::floor(leave[x] - margin)));
      const int d1 = static_cast<int>(std::ceil(enter[x] + margin));
      // A disparity whose block leaves the right image: not ruled out.
      bool matched = d1 + 1 > cx - r;
      // Whole and half disparities (the half: the mean of the two columns either side), so a
      // surface between two whole disparities is not missed.
      for (int twice = 2 * d0; twice <= 2 * d1 && !matched; ++twice) {
        const int d = twice / 2;
        const bool half = twice % 2 == 1;
        double rs = 0, rq = 0, cross = 0;
        for (int dy = -r, k = 0; dy <= r; ++dy) {
          const float* row = right.ptr<float>(cy + dy) + (cx - d);
          for (int dx = -r; dx <= r; ++dx, ++k) {
            const double v = half ? 0.5 * (row[dx] + row[dx - 1]) : row[dx];
            rs += v;
            rq += v * v;
            cross += block[k] * v;
          }
        }
        const double right_power = rq - rs * rs / n;
        const double zncc = right_power > 0 ? cross / std::sqrt(power * right_power) : 0.0;
        matched = zncc >= t.max_zncc;
      }
      if (!matched) none.at<uint8_t>(y, x) = 255;
    }
  }
  return none;
}

}  // namespace pallet::volume_internal
