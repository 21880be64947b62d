#include "pallet/stereo/search_window.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace pallet {

// The nearest depth a search window may reach: nearer, the window reaches into the camera itself
// (a ZED's own nearest depth is 0.1-0.3 m); an expected face there is a mistake in its position.
constexpr double kNearestDepthM = 0.1;
// A window narrower or lower than this holds no face of the envelope (the long side at its
// farthest spans hundreds of pixels) and leaves the matcher's blocks and tiles no room.
constexpr int kMinWindowSidePx = 16;

void SearchWindowOptions::Check() const {
  if (!(std::isfinite(margin_mm) && margin_mm >= 0) ||
      !(std::isfinite(depth_margin_mm) && depth_margin_mm >= 0)) {
    throw std::invalid_argument("search window: the margins must be finite and not negative");
  }
  if (!std::isfinite(min_disparity_override_px) || !std::isfinite(max_disparity_override_px)) {
    throw std::invalid_argument("search window: the disparity override must be finite");
  }
  if (roi_override_px.width < 0 || roi_override_px.height < 0) {
    throw std::invalid_argument("search window: the region override has a negative size");
  }
  // Far beyond any image, and small enough that the override's corners fit an int.
  constexpr int kMaxOverridePx = 1 << 24;
  if (std::abs(static_cast<int64_t>(roi_override_px.x)) > kMaxOverridePx ||
      std::abs(static_cast<int64_t>(roi_override_px.y)) > kMaxOverridePx ||
      roi_override_px.width > kMaxOverridePx || roi_override_px.height > kMaxOverridePx) {
    throw std::invalid_argument("search window: the region override lies more than " +
                                std::to_string(kMaxOverridePx) + " px from the image");
  }
  if (max_window_px < 1 || !(std::isfinite(max_disparity_range_px) && max_disparity_range_px > 0)) {
    throw std::invalid_argument(
        "search window: max_window_px and max_disparity_range_px must be positive");
  }
}

Eigen::Vector3d DefaultExpectedFaceCenter(const EnvelopeOptions& envelope, PalletSide side) {
  return {0.0, 0.0, envelope.NominalDistanceMm(side) / 1000.0};
}

bool ComputeSearchWindow(const SearchWindowOptions& options, const EnvelopeOptions& envelope,
                         const Rectification& rect, cv::Size image_size, PalletSide side,
                         const Eigen::Vector3d& expected, SearchWindow* window,
                         std::string* error) {
  options.Check();
  std::ostringstream message;
  if (!expected.allFinite()) {
    *error = "the expected face centre is not finite";
    return false;
  }
  const PalletFace& face = options.Model().Face(side);
  const EnvelopeOptions& e = envelope;
  const double half_width = face.width_m / 2 + (e.MaxLateralMm() + options.margin_mm) / 1000.0;
  const double half_height = face.height_m / 2 + (e.MaxVerticalMm() + options.margin_mm) / 1000.0;
  // A yawed face brings one end nearer and takes the other further.
  const double yaw_depth = face.width_m / 2 * std::sin(e.pallet_yaw_deg * M_PI / 180.0);
  const double depth_range = (e.MaxDepthMm() + options.depth_margin_mm) / 1000.0 + yaw_depth;
  window->min_depth_m = expected.z() - depth_range;
  window->max_depth_m = expected.z() + depth_range;
  if (!(window->min_depth_m > kNearestDepthM)) {
    message << "the expected face at z = " << expected.z() * 1000.0
            << " mm leaves a search window that reaches behind the camera (nearest depth "
            << window->min_depth_m * 1000.0 << " mm)";
    *error = message.str();
    return false;
  }
  const double f = rect.FocalPx(), fy = rect.P1(1, 1), cx = rect.CxPx(), cy = rect.CyPx();
  const double fb = f * rect.BaselineM();

  // The image region: the envelope's corners at the nearest and the furthest depth.
  cv::Rect roi = options.roi_override_px;
  cv::Rect full_roi;
  if (roi.empty()) {  // no override (its area may not fit an int)
    double u_min = 1e18, u_max = -1e18, v_min = 1e18, v_max = -1e18;
    for (double z : {window->min_depth_m, window->max_depth_m}) {
      for (double dx : {-half_width, half_width}) {
        for (double dy : {-half_height, half_height}) {
          const double u = cx + f * (expected.x() + dx) / z;
          const double v = cy + fy * (expected.y() + dy) / z;
          u_min = std::min(u_min, u);
          u_max = std::max(u_max, u);
          v_min = std::min(v_min, v);
          v_max = std::max(v_max, v);
        }
      }
    }
    // A focal length or an expected centre far off the image can project the corners anywhere
    // (or to NaN): kept to where an int holds them, such a window fails the check below.
    auto pixel = [](double coordinate) {
      constexpr double kLimit = 1 << 24;
      return static_cast<int>(std::isnan(coordinate) ? kLimit
                                                     : std::clamp(coordinate, -kLimit, kLimit));
    };
    full_roi = cv::Rect(cv::Point(pixel(std::floor(u_min)), pixel(std::floor(v_min))),
                        cv::Point(pixel(std::ceil(u_max)) + 1, pixel(std::ceil(v_max)) + 1));
  } else {
    full_roi = roi;
  }
  roi = full_roi & cv::Rect(cv::Point(0, 0), image_size);
  // Most of the window must be in the image; a face half outside cannot be localised. (Areas in
  // double: a window's may not fit an int.)
  const double full_area = static_cast<double>(full_roi.width) * full_roi.height;
  if (static_cast<double>(roi.width) * roi.height < full_area / 2 || roi.width < kMinWindowSidePx ||
      roi.height < kMinWindowSidePx) {
    message << "the search window [x " << full_roi.x << ", y " << full_roi.y << ", "
            << full_roi.width << " x " << full_roi.height << " px] lies outside the "
            << image_size.width << "x" << image_size.height << " image";
    *error = message.str();
    return false;
  }
  if (static_cast<double>(roi.width) * roi.height > options.max_window_px) {
    message << "the search window [x " << roi.x << ", y " << roi.y << ", " << roi.width << " x "
            << roi.height << " px] has more than max_window_px (" << options.max_window_px
            << ") pixels: the face at z = " << expected.z() * 1000.0
            << " mm with a focal length of " << f
            << " px would be far larger than the product's cameras see it";
    *error = message.str();
    return false;
  }
  window->roi_px = roi;

  window->min_disparity_px = fb / window->max_depth_m;
  window->max_disparity_px = fb / window->min_depth_m;
  if (options.max_disparity_override_px > options.min_disparity_override_px) {
    window->min_disparity_px = options.min_disparity_override_px;
    window->max_disparity_px = options.max_disparity_override_px;
    const double expected_disparity = fb / expected.z();
    if (!(window->min_disparity_px > 0) || expected_disparity < window->min_disparity_px ||
        expected_disparity > window->max_disparity_px) {
      message << "the disparity range [" << window->min_disparity_px << ", "
              << window->max_disparity_px << "] px cannot hold the expected depth "
              << expected.z() * 1000.0 << " mm (disparity " << expected_disparity << " px)";
      *error = message.str();
      return false;
    }
    window->max_depth_m = fb / window->min_disparity_px;
    window->min_depth_m = fb / window->max_disparity_px;
  }
  if (window->max_disparity_px - window->min_disparity_px > options.max_disparity_range_px) {
    message << "the disparity range [" << window->min_disparity_px << ", "
            << window->max_disparity_px << "] px is wider than max_disparity_range_px ("
            << options.max_disparity_range_px << ")";
    *error = message.str();
    return false;
  }
  if (window->max_disparity_px >= roi.x + roi.width) {
    message << "the largest disparity " << window->max_disparity_px
            << " px leaves no pixel of the search window a match in the right image";
    *error = message.str();
    return false;
  }
  return true;
}

}  // namespace pallet
