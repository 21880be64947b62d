#pragma once

// Internal to the stereo calibration (src/calib/stereo_calibration.cc): the chessboard's corners
// in every view, with a time limit per image, and the hints the calibration's message gives
// when the board was not found.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pallet/calib/stereo_calibration.h"

namespace pallet::calibration_internal {

// Finds the corners of every view in both images (the two lists of a view in the same order),
// each search within detection.max_seconds_per_image; after detection.max_timeouts searches ran
// out of time with no board found anywhere, the rest are not searched. *image_size: the views'
// size. Throws InputError for an empty image or views of different sizes.
std::vector<CalibrationViewResult> DetectViews(const CornerDetectionOptions& detection,
                                               const CalibrationBoard& board,
                                               const std::vector<CalibrationView>& views,
                                               cv::Size* image_size);

// When the board was found in no image at all: the board sizes a user most often gives instead
// of the inner corners, tried on the first views' left images ("" when none is found either).
std::string BoardSizeHint(const CornerDetectionOptions& detection, const CalibrationBoard& board,
                          const std::vector<CalibrationView>& views,
                          const std::vector<CalibrationViewResult>& results);

// "; N views were skipped ..." when the detector ran out of time on some images ("" otherwise).
std::string TimeoutNote(const CornerDetectionOptions& detection,
                        const std::vector<CalibrationViewResult>& results);

// The names of the images whose board was not found ("name (left)", "name (right)").
std::vector<std::string> NotFoundNames(const std::vector<CalibrationViewResult>& views);

}  // namespace pallet::calibration_internal
