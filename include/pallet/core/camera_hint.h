#pragma once

// What the camera should change when a frame's region is too dark or too bright to decide (the
// localizer's search window, the volume check's box).
#include <string>

#include <opencv2/core.hpp>

namespace pallet {

// The factor on the exposure (time or gain) that brings the region's mean grey level to a target
// (for an overexposed region at most 0.5: the saturated pixels' level is unknown, so a camera's
// exposure loop repeats it), and the region as the auto-exposure (metering) region, in pixels of
// the rectified left image.
struct CameraHint {
  bool present = false;
  double exposure_factor = 1.0;
  cv::Rect exposure_region_px;
  double mean_grey = 0.0;        // the region's, on the 8-bit scale
  double saturated_share = 0.0;  // of the region's pixels
  std::string advice;            // a sentence for the log
};

// Makes `hint` (its mean_grey and exposure_region_px set) present, for a region too dark or, with
// `overexposed`, too bright: the factor towards `target_mean_grey` (at most 16 for a dark one:
// beyond it the frame is black, not dim, and the camera's own exposure range is the question; at
// most 0.5 for a bright one) and the advice, which names the region ("the search window").
void AimExposure(double target_mean_grey, bool overexposed, const std::string& region,
                 CameraHint* hint);

// Caps a present hint's factor at `max_factor` (not below 1) where it is higher, and rewrites its
// advice (for `region`, as AimExposure named it) to say so and why (`because`: another region
// the frame needs would saturate, say).
void CapExposure(double max_factor, const std::string& region, const std::string& because,
                 CameraHint* hint);

}  // namespace pallet
