#pragma once

// The depth stage's segment-plane completion (SegmentCompletionOptions says what it does).
#include <opencv2/core.hpp>

#include "pallet/stereo/image_noise.h"
#include "pallet/stereo/segment_completion.h"

namespace pallet {

// `left` is the left image's work area (CV_32F, 8-bit scale), whose pixel
// (x + offset.x, y + offset.y) is the map's (x, y); row y + offset.y of `right_rows` is the same
// row of the right image over its full width, whose column right_x0 + x' is seen by the work
// area's column x' at disparity 0. `disparity` (CV_32F, NaN where invalid) and `valid` (CV_8U,
// 0 or 255) are the map, updated in place; `completed` becomes 255 where a pixel was completed
// and 0 elsewhere. Returns the number of completed pixels.
int CompleteBySegmentPlanes(const SegmentCompletionOptions& options, const cv::Mat& left,
                            cv::Point offset, const cv::Mat& right_rows, int right_x0,
                            const NoiseModel& noise, cv::Mat* disparity, cv::Mat* valid,
                            cv::Mat* completed);

}  // namespace pallet
