// The camera hint's factor and advice (pallet/core/camera_hint.h).
#include "pallet/core/camera_hint.h"

#include <algorithm>
#include <sstream>

namespace pallet {
namespace {

constexpr double kMaxFactor = 16.0;

void WriteAdvice(const std::string& region, CameraHint* hint) {
  const cv::Rect& r = hint->exposure_region_px;
  std::ostringstream what;
  what.setf(std::ios::fixed);
  what.precision(2);
  what << "set the exposure (time or gain) to " << hint->exposure_factor
       << " times the current one, metering on " << region << " (" << r.width << "x" << r.height
       << " px at " << r.x << ", " << r.y << ")";
  hint->advice = what.str();
}

}  // namespace

void AimExposure(double target_mean_grey, bool overexposed, const std::string& region,
                 CameraHint* hint) {
  hint->present = true;
  hint->exposure_factor =
      overexposed ? std::min(target_mean_grey / std::max(hint->mean_grey, 1.0), 0.5)
                  : std::min(target_mean_grey / std::max(hint->mean_grey, 0.5), kMaxFactor);
  WriteAdvice(region, hint);
}

void CapExposure(double max_factor, const std::string& region, const std::string& because,
                 CameraHint* hint) {
  if (!hint->present || !(hint->exposure_factor > max_factor)) return;
  hint->exposure_factor = std::max(max_factor, 1.0);
  WriteAdvice(region, hint);
  hint->advice += ", no more: " + because;
}

}  // namespace pallet
