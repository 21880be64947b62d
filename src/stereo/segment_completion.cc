#include "segment_completion.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "../core/require.h"

namespace pallet {
namespace {

constexpr char kContext[] = "segment completion: ";  // what Check()'s errors begin with

// The standard deviation of one component of the central-difference gradient, (I(x+1) -
// I(x-1)) / 2, of white noise of unit variance smoothed by the Gaussian `kernel` (separable):
// the root of the sum of squares of the combined filter's taps.
double GradientNoiseGain(const cv::Mat& kernel) {
  const int n = kernel.rows;
  double smooth = 0, derivative = 0;
  for (int i = 0; i < n; ++i) smooth += kernel.at<double>(i) * kernel.at<double>(i);
  for (int i = -1; i <= n; ++i) {
    const double before = i - 1 >= 0 && i - 1 < n ? kernel.at<double>(i - 1) : 0.0;
    const double after = i + 1 >= 0 && i + 1 < n ? kernel.at<double>(i + 1) : 0.0;
    derivative += 0.25 * (before - after) * (before - after);
  }
  return std::sqrt(smooth * derivative);
}

// 255 where a pixel of `l` is not on an edge: where the gradient of `l` smoothed by a Gaussian
// of edge_smoothing_px is at most edge_noise_sigmas times its standard deviation for pure image
// noise at the pixel's grey level, or below min_edge_grey_per_px.
cv::Mat MarkInside(const SegmentCompletionOptions& o, const cv::Mat& l, const NoiseModel& noise) {
  const int rows = l.rows, cols = l.cols;
  const double sigma = o.edge_smoothing_px;
  const int ksize = 2 * static_cast<int>(std::ceil(3 * sigma)) + 1;
  const cv::Mat kernel = cv::getGaussianKernel(ksize, sigma, CV_64F);
  const float gain2 = static_cast<float>(std::pow(GradientNoiseGain(kernel), 2));
  cv::Mat smooth;
  cv::sepFilter2D(l, smooth, CV_32F, kernel, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  const float sigmas2 = static_cast<float>(o.edge_noise_sigmas * o.edge_noise_sigmas);
  const float floor2 = static_cast<float>(o.min_edge_grey_per_px * o.min_edge_grey_per_px);
  cv::Mat inside(rows, cols, CV_8U);
  for (int y = 0; y < rows; ++y) {
    const float* s = smooth.ptr<float>(y);
    const float* up = smooth.ptr<float>(std::max(y - 1, 0));
    const float* down = smooth.ptr<float>(std::min(y + 1, rows - 1));
    uint8_t* in = inside.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      const float gx = 0.5f * (s[std::min(x + 1, cols - 1)] - s[std::max(x - 1, 0)]);
      const float gy = 0.5f * (down[x] - up[x]);
      const float g2 = gx * gx + gy * gy;
      const float noise2 = gain2 * static_cast<float>(noise.At(s[x]));
      in[x] = g2 > std::max(sigmas2 * noise2, floor2) ? 0 : 255;
    }
  }
  return inside;
}

// Least-squares sums of a plane d = a + b (x - x0) + c (y - y0) over a segment's pixels.
struct PlaneSums {
  double n = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0, d = 0, xd = 0, yd = 0;
  void Add(double px, double py, double pd) {
    n += 1;
    x += px;
    y += py;
    xx += px * px;
    xy += px * py;
    yy += py * py;
    d += pd;
    xd += px * pd;
    yd += py * pd;
  }
  // Solves for (a, b, c) about (0, 0); false where the pixels do not span a plane.
  bool Solve(Eigen::Vector3d* abc) const {
    Eigen::Matrix3d m;
    m << n, x, y, x, xx, xy, y, xy, yy;
    const Eigen::Vector3d rhs(d, xd, yd);
    Eigen::LDLT<Eigen::Matrix3d> ldlt(m);
    if (ldlt.info() != Eigen::Success || ldlt.rcond() < 1e-12) return false;
    *abc = ldlt.solve(rhs);
    return abc->allFinite();
  }
};

struct Segment {
  PlaneSums first, inliers;
  Eigen::Vector3d plane = Eigen::Vector3d::Zero();  // about the map's origin
  bool fitted = false, accepted = false;
  int x_min = std::numeric_limits<int>::max(), x_max = -1;
  int y_min = std::numeric_limits<int>::max(), y_max = -1;
  double grey_sum = 0, grey_sum2 = 0;
  double At(int x, int y) const { return plane[0] + plane[1] * x + plane[2] * y; }
};

// Each segment's plane through its measured pixels, then again through the inliers of that;
// accepted where enough pixels are inliers and the segment is bright enough against the noise.
// `labels`: the segments (0: an edge), `count` of them.
std::vector<Segment> FitSegments(const SegmentCompletionOptions& o, const cv::Mat& l,
                                 const cv::Mat& labels, int count, const cv::Mat& disparity,
                                 const cv::Mat& valid, const NoiseModel& noise) {
  const int rows = disparity.rows, cols = disparity.cols;
  std::vector<Segment> segments(static_cast<size_t>(count));
  for (int y = 0; y < rows; ++y) {
    const int* label = labels.ptr<int>(y);
    const float* d = disparity.ptr<float>(y);
    const uint8_t* v = valid.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (label[x] > 0 && v[x] && std::isfinite(d[x])) segments[label[x]].first.Add(x, y, d[x]);
    }
  }
  for (Segment& s : segments) {
    s.fitted = s.first.n >= o.min_measured_pixels && s.first.Solve(&s.plane);
  }
  for (int y = 0; y < rows; ++y) {
    const int* label = labels.ptr<int>(y);
    const float* d = disparity.ptr<float>(y);
    const uint8_t* v = valid.ptr<uint8_t>(y);
    const float* g = l.ptr<float>(y);
    for (int x = 0; x < cols; ++x) {
      if (label[x] <= 0 || !v[x] || !std::isfinite(d[x])) continue;
      Segment& s = segments[label[x]];
      if (!s.fitted || std::abs(d[x] - s.At(x, y)) > o.plane_inlier_px) continue;
      s.inliers.Add(x, y, d[x]);
      s.x_min = std::min(s.x_min, x);
      s.x_max = std::max(s.x_max, x);
      s.y_min = std::min(s.y_min, y);
      s.y_max = std::max(s.y_max, y);
      s.grey_sum += g[x];
      s.grey_sum2 += static_cast<double>(g[x]) * g[x];
    }
  }
  for (Segment& s : segments) {
    s.accepted = s.fitted && s.inliers.n >= o.min_measured_pixels &&
                 s.inliers.n >= o.min_inlier_share * s.first.n && s.inliers.Solve(&s.plane);
    if (!s.accepted) continue;
    const double mean = s.grey_sum / s.inliers.n;
    s.accepted = mean >= o.min_grey_to_noise * std::sqrt(noise.At(mean));
  }

  return segments;
}

// The pixels to complete, at their segment's plane's disparity.
struct Candidates {
  cv::Mat disparity;  // CV_32F, NaN where no candidate
  cv::Mat mask;       // CV_32F, 1 at a candidate
  int count = 0;
};

// The candidates: unmeasured pixels of an accepted segment near its inlier measurements,
// inside the span of its measurements and of their grey levels.
Candidates FindCandidates(const SegmentCompletionOptions& o, const cv::Mat& l,
                          const cv::Mat& labels, const std::vector<Segment>& segments,
                          const cv::Mat& disparity, const cv::Mat& valid, const NoiseModel& noise) {
  const int rows = disparity.rows, cols = disparity.cols;
  // How far each pixel is from the nearest inlier measurement of an accepted segment.
  cv::Mat far_from_inliers(rows, cols, CV_8U, cv::Scalar(255));
  for (int y = 0; y < rows; ++y) {
    const int* label = labels.ptr<int>(y);
    const float* d = disparity.ptr<float>(y);
    const uint8_t* v = valid.ptr<uint8_t>(y);
    uint8_t* f = far_from_inliers.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (label[x] <= 0 || !v[x] || !std::isfinite(d[x])) continue;
      const Segment& s = segments[label[x]];
      if (s.accepted && std::abs(d[x] - s.At(x, y)) <= o.plane_inlier_px) f[x] = 0;
    }
  }
  cv::Mat inlier_distance;
  cv::distanceTransform(far_from_inliers, inlier_distance, cv::DIST_L2, cv::DIST_MASK_3);

  // The candidates: unmeasured pixels of an accepted segment, inside the span of its
  // measurements and of their grey levels, at the plane's disparity.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat candidate_d(rows, cols, CV_32F, cv::Scalar(nan));
  cv::Mat candidate(rows, cols, CV_32F, cv::Scalar(0));
  int candidates = 0;
  for (int y = 0; y < rows; ++y) {
    const int* label = labels.ptr<int>(y);
    const uint8_t* v = valid.ptr<uint8_t>(y);
    const float* g = l.ptr<float>(y);
    float* cd = candidate_d.ptr<float>(y);
    float* c = candidate.ptr<float>(y);
    for (int x = 0; x < cols; ++x) {
      if (label[x] <= 0 || v[x]) continue;
      const Segment& s = segments[label[x]];
      if (!s.accepted || inlier_distance.at<float>(y, x) > o.max_fill_distance_px ||
          x < s.x_min - o.span_margin_px || x > s.x_max + o.span_margin_px ||
          y < s.y_min - o.span_margin_px || y > s.y_max + o.span_margin_px) {
        continue;
      }
      const double mean = s.grey_sum / s.inliers.n;
      const double spread2 =
          std::max(0.0, s.grey_sum2 / s.inliers.n - mean * mean) + noise.At(g[x]);
      const double margin = o.grey_margin_sigmas * std::sqrt(spread2);
      if (std::abs(g[x] - mean) > margin) continue;
      cd[x] = static_cast<float>(s.At(x, y));
      c[x] = 1.0f;
      ++candidates;
    }
  }
  return {candidate_d, candidate, candidates};
}

// Completes the candidates whose window is photo-consistent; returns how many.
int CompleteConsistent(const SegmentCompletionOptions& o, const cv::Mat& l, cv::Point offset,
                       const cv::Mat& right_rows, int right_x0, const NoiseModel& noise,
                       const Candidates& candidates, cv::Mat* disparity, cv::Mat* valid,
                       cv::Mat* completed) {
  const int rows = disparity->rows, cols = disparity->cols;
  const cv::Mat& candidate_d = candidates.disparity;
  const cv::Mat& candidate = candidates.mask;
  // Photo-consistency: left minus the right image warped by the candidates' disparities, its
  // variance over the candidates of each window (over the candidates' bounding box only).
  const cv::Rect box = cv::boundingRect(candidate > 0);
  const int pad = o.consistency_window_px / 2;
  const cv::Rect area =
      cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) &
      cv::Rect(0, 0, cols, rows);
  const int last = right_rows.cols - 1;
  cv::Mat residual(area.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < area.height; ++y) {
    const float* cd = candidate_d.ptr<float>(area.y + y) + area.x;
    const float* g = l.ptr<float>(area.y + y) + area.x;
    const float* r = right_rows.ptr<float>(area.y + y + offset.y);
    float* e = residual.ptr<float>(y);
    for (int x = 0; x < area.width; ++x) {
      if (!std::isfinite(cd[x])) continue;
      const float xr = static_cast<float>(right_x0 + offset.x + area.x + x) - cd[x];
      if (!(xr >= 0.0f && xr < static_cast<float>(last))) continue;
      const int i0 = static_cast<int>(xr);
      const float t = xr - static_cast<float>(i0);
      e[x] = g[x] - ((1.0f - t) * r[i0] + t * r[i0 + 1]);
    }
  }
  cv::Mat residual2 = residual.mul(residual);
  const cv::Size window(o.consistency_window_px, o.consistency_window_px);
  cv::Mat n_sum, e_sum, e2_sum;
  cv::boxFilter(candidate(area), n_sum, CV_32F, window, {-1, -1}, false, cv::BORDER_CONSTANT);
  cv::boxFilter(residual, e_sum, CV_32F, window, {-1, -1}, false, cv::BORDER_CONSTANT);
  cv::boxFilter(residual2, e2_sum, CV_32F, window, {-1, -1}, false, cv::BORDER_CONSTANT);

  // A candidate is completed where its window agrees within the pair's noise (twice the image
  // noise) at the plane's disparity.
  const float min_samples = 0.5f * static_cast<float>(window.area());
  const float ratio = static_cast<float>(2.0 * o.max_residual_ratio);
  int done = 0;
  for (int y = 0; y < area.height; ++y) {
    const float* cd = candidate_d.ptr<float>(area.y + y) + area.x;
    const float* n = n_sum.ptr<float>(y);
    const float* es = e_sum.ptr<float>(y);
    const float* e2 = e2_sum.ptr<float>(y);
    const float* g = l.ptr<float>(area.y + y) + area.x;
    float* d = disparity->ptr<float>(area.y + y) + area.x;
    uint8_t* v = valid->ptr<uint8_t>(area.y + y) + area.x;
    uint8_t* done_row = completed->ptr<uint8_t>(area.y + y) + area.x;
    for (int x = 0; x < area.width; ++x) {
      if (!std::isfinite(cd[x]) || n[x] < min_samples) continue;
      const float mean = es[x] / n[x];
      const float var = e2[x] / n[x] - mean * mean;
      if (var > ratio * static_cast<float>(noise.At(g[x]))) continue;
      d[x] = cd[x];
      v[x] = 255;
      done_row[x] = 255;
      ++done;
    }
  }
  return done;
}

}  // namespace

void SegmentCompletionOptions::Check() const {
  Require(std::isfinite(edge_smoothing_px) && edge_smoothing_px >= 0.5 && edge_smoothing_px <= 4,
          kContext, "edge_smoothing_px must be 0.5..4");
  Require(std::isfinite(edge_noise_sigmas) && edge_noise_sigmas > 0, kContext,
          "edge_noise_sigmas must be > 0");
  Require(std::isfinite(min_edge_grey_per_px) && min_edge_grey_per_px >= 0, kContext,
          "min_edge_grey_per_px must be >= 0");
  Require(edge_dilation_px >= 0 && edge_dilation_px <= 8, kContext,
          "edge_dilation_px must be 0..8");
  Require(std::isfinite(min_grey_to_noise) && min_grey_to_noise >= 0, kContext,
          "min_grey_to_noise must be >= 0");
  Require(min_measured_pixels >= 3, "segment completion: min_measured_pixels must be >= 3");
  Require(std::isfinite(plane_inlier_px) && plane_inlier_px > 0, kContext,
          "plane_inlier_px must be > 0");
  Require(std::isfinite(min_inlier_share) && min_inlier_share > 0 && min_inlier_share <= 1,
          kContext, "min_inlier_share must be in (0, 1]");
  Require(span_margin_px >= 0, "segment completion: span_margin_px must be >= 0");
  Require(std::isfinite(max_fill_distance_px) && max_fill_distance_px > 0, kContext,
          "max_fill_distance_px must be > 0");
  Require(std::isfinite(grey_margin_sigmas) && grey_margin_sigmas > 0, kContext,
          "grey_margin_sigmas must be > 0");
  Require(consistency_window_px >= 3 && consistency_window_px % 2 == 1, kContext,
          "consistency_window_px must be odd, >= 3");
  Require(std::isfinite(max_residual_ratio) && max_residual_ratio > 0, kContext,
          "max_residual_ratio must be > 0");
}

int CompleteBySegmentPlanes(const SegmentCompletionOptions& o, const cv::Mat& left,
                            cv::Point offset, const cv::Mat& right_rows, int right_x0,
                            const NoiseModel& noise, cv::Mat* disparity, cv::Mat* valid,
                            cv::Mat* completed) {
  const int rows = disparity->rows, cols = disparity->cols;
  *completed = cv::Mat::zeros(rows, cols, CV_8U);
  if (!o.enabled || rows < 3 || cols < 3) return 0;
  const cv::Mat l = left(cv::Rect(offset, disparity->size()));

  // Edges against the noise: the smoothed image's gradient beyond what noise alone gives.
  cv::Mat inside = MarkInside(o, l, noise);  // 255: not an edge
  if (o.edge_dilation_px > 0) {
    const int k = 2 * o.edge_dilation_px + 1;
    cv::erode(inside, inside, cv::getStructuringElement(cv::MORPH_RECT, {k, k}), {-1, -1}, 1,
              cv::BORDER_REPLICATE);
  }
  cv::Mat labels;
  const int count = cv::connectedComponents(inside, labels, 4, CV_32S);
  if (count <= 1) return 0;

  const std::vector<Segment> segments = FitSegments(o, l, labels, count, *disparity, *valid, noise);
  const Candidates candidates = FindCandidates(o, l, labels, segments, *disparity, *valid, noise);
  if (candidates.count == 0) return 0;
  return CompleteConsistent(o, l, offset, right_rows, right_x0, noise, candidates, disparity, valid,
                            completed);
}

}  // namespace pallet
