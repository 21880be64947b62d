#pragma once

// Internal to the volume check (src/rack/volume.cc): the second look at the lines of sight the
// depth stage left unmeasured (VolumeOptions::behind_test).
#include <opencv2/core.hpp>

#include "pallet/stereo/image_noise.h"

namespace pallet::volume_internal {

struct BehindTest {
  int block_px = 7;
  double margin_px = 0.5;  // at the images' size
  double cost_ratio = 0.8;
  double min_gradient_grey = 1.0;
  // Against the image's noise (sigma at the block's grey level, at the images' size): the
  // block's mean gradient at least min_texture_noise times sigma, and the best match in front
  // worse than the best behind by at least min_separation_noise times sigma sqrt(block pixels)
  // (the spread of a sum of absolute differences of noise alone).
  double min_texture_noise = 3.0;
  double min_separation_noise = 3.0;
  NoiseModel noise;
};

// `left` and `right`: the rectified grey images (CV_32F, 8-bit scale) at the size tested, their
// rows `rows` filled. For each pixel of `roi` whose `test` (CV_8U, roi's size) is set: whether the
// sum of absolute differences of its block's horizontal and vertical grey-level gradients is
// lower, by `cost_ratio`, at some integer disparity at most `leave_px` - margin_px (the surface it
// sees lies beyond where its line of sight leaves the box: `leave_px`, CV_32F, roi's size, NaN
// where the line misses the box) than at every disparity from `leave_px` + margin_px up to
// `max_disparity_px` (and by more than noise gives), and its block's mean gradient is at least
// min_gradient_grey and above the noise's. The
// disparities searched are min_disparity_px..max_disparity_px. Returns CV_8U of roi's size, 255
// where the surface is behind.
cv::Mat ClearlyBehind(const BehindTest& t, const cv::Mat& left, const cv::Mat& right,
                      const cv::Range& rows, const cv::Rect& roi, const cv::Mat& leave_px,
                      const cv::Mat& test, int min_disparity_px, int max_disparity_px);

// The occlusion test's second part (VolumeOptions::occlusion_test): for each pixel of `roi` whose
// `test` is set, whether its block (block_px, grey levels) shows texture (its spread at least
// min_texture_noise times the noise's sigma at its grey level, and at least min_spread_grey)
// and matches nowhere in the box: its normalised cross-correlation with the right image's block
// stays below max_zncc at every whole and half disparity from `leave_px` - margin_px to
// `enter_px` + margin_px (where its line of sight leaves and enters the box; CV_32F, roi's size).
// Images and rows as for ClearlyBehind. Returns CV_8U of roi's size, 255 where no match inside was
// found.
struct InsideMatchTest {
  int block_px = 7;
  double margin_px = 0.5;
  double max_zncc = 0.6;
  double min_spread_grey = 1.0;
  double min_texture_noise = 2.0;
  NoiseModel noise;
};
cv::Mat NoMatchInside(const InsideMatchTest& t, const cv::Mat& left, const cv::Mat& right,
                      const cv::Range& rows, const cv::Rect& roi, const cv::Mat& enter_px,
                      const cv::Mat& leave_px, const cv::Mat& test);

}  // namespace pallet::volume_internal
