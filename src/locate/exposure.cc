// The exposure check of a search window: too dark or too bright to tell whether a pallet is
// there, and what the camera should change (CameraHint).
#include <algorithm>
#include <sstream>

#include <opencv2/core.hpp>

#include "../core/grey_scale.h"
#include "search_steps.h"

namespace pallet::locate {

ExposureCheck CheckExposure(const LocalizerOptions& o, const cv::Mat& window, int depth,
                            const cv::Rect& roi) {
  ExposureCheck check;
  if (window.empty()) return check;
  double max_value = 0.0;
  cv::minMaxLoc(window, nullptr, &max_value);
  const double full_scale = FullScale(depth, max_value, o.stereo.input_full_scale_grey);
  check.full_scale = full_scale;
  const double mean = cv::mean(window)[0] * 255.0 / full_scale;
  const double saturated = static_cast<double>(cv::countNonZero(
                               window >= o.saturation_share_of_full_scale * full_scale)) /
                           window.total();
  std::ostringstream why;
  why.setf(std::ios::fixed);
  why.precision(1);
  CameraHint& hint = check.hint;
  hint.mean_grey = mean;
  hint.saturated_share = saturated;
  hint.exposure_region_px = roi;
  if (mean < o.min_mean_grey) {
    why << "the search window is underexposed (mean grey level " << mean << " of 255, at least "
        << o.min_mean_grey << " needed)";
    AimExposure(o.target_mean_grey, false, "the search window", &hint);
  } else if (saturated > o.max_saturated_share) {
    why << "the search window is overexposed (" << saturated * 100 << "% of its pixels saturated, "
        << "at most " << o.max_saturated_share * 100 << "%)";
    AimExposure(o.target_mean_grey, true, "the search window", &hint);
  }
  check.problem = why.str();
  return check;
}

}  // namespace pallet::locate
