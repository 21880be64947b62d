#pragma once

#include <opencv2/core.hpp>

namespace pallet {
namespace detail {

// The speckle filter of the depth stage (as OpenCV's filterSpeckles on the disparities in 1/16 px):
// labels the regions of `disparity` (CV_32F) over the pixels `valid` (CV_8U, 0 or 255) marks,
// 4-neighbours joining where both are valid and their disparities, rounded to 1/16 px, differ by
// at most `range_sixteenths`; clears `keep` (CV_8U of the same size, 255 -> 0) for the pixels of
// regions of at most max_pixels pixels.
void LabelSpeckles(const cv::Mat& disparity, const cv::Mat& valid, int max_pixels,
                   int range_sixteenths, cv::Mat* keep);

}  // namespace detail
}  // namespace pallet
