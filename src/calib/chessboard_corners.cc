// Chessboard inner corners at sub-pixel precision: OpenCV's detector on a copy of at most
// CornerDetectionOptions::detection_max_width_px, then cv::cornerSubPix on the full image.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/calib/stereo_calibration.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"

namespace pallet {
namespace {

// An 8-bit grey copy of an image: colour is converted, deeper images are stretched to 0..255.
cv::Mat ToGrey8(const cv::Mat& image) {
  if (image.empty()) throw InputError("the image is empty");
  if (image.depth() == CV_8U && image.channels() == 1) return image;
  if (image.depth() == CV_8U && (image.channels() == 3 || image.channels() == 4)) {
    cv::Mat grey;
    cv::cvtColor(image, grey, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    return grey;
  }
  const cv::Mat grey_float = ToGreyFloat(image);
  cv::Mat grey;
  cv::normalize(grey_float, grey, 0.0, 255.0, cv::NORM_MINMAX, CV_8U);
  return grey;
}

// The shortest distance between neighbouring corners of the grid, in pixels.
double SmallestSquarePx(const std::vector<cv::Point2f>& corners, cv::Size grid) {
  double smallest = std::numeric_limits<double>::infinity();
  for (int y = 0; y < grid.height; ++y) {
    for (int x = 0; x < grid.width; ++x) {
      const cv::Point2f& p = corners[y * grid.width + x];
      if (x + 1 < grid.width)
        smallest = std::min(smallest, cv::norm(corners[y * grid.width + x + 1] - p));
      if (y + 1 < grid.height)
        smallest = std::min(smallest, cv::norm(corners[(y + 1) * grid.width + x] - p));
    }
  }
  return smallest;
}

}  // namespace

void CalibrationBoard::Check() const {
  if (inner_corners.width < 2 || inner_corners.height < 2) {
    throw std::invalid_argument("the board needs at least 2x2 inner corners, got " +
                                std::to_string(inner_corners.width) + "x" +
                                std::to_string(inner_corners.height));
  }
  if (!(square_m > 0.0) || !std::isfinite(square_m)) {
    throw std::invalid_argument("the board's square size must be positive");
  }
}

void CornerDetectionOptions::Check() const {
  if (detection_max_width_px < 160) {
    throw std::invalid_argument("detection_max_width_px must be at least 160 pixels");
  }
  if (max_subpixel_half_window_px < 2) {
    throw std::invalid_argument("max_subpixel_half_window_px must be at least 2 pixels");
  }
  if (subpixel_max_iterations < 1 || !(subpixel_epsilon_px > 0.0)) {
    throw std::invalid_argument("the sub-pixel refinement needs iterations >= 1 and epsilon > 0");
  }
  if (std::isnan(max_seconds_per_image) || max_timeouts < 1) {
    throw std::invalid_argument(
        "max_seconds_per_image must be a number (0 or less: no bound), max_timeouts at least 1");
  }
}

bool FindBoardCorners(const CornerDetectionOptions& options, const CalibrationBoard& board,
                      const cv::Mat& image, std::vector<cv::Point2f>* corners) {
  options.Check();
  board.Check();
  const cv::Mat grey = ToGrey8(image);
  double scale = 1.0;
  cv::Mat detect = grey;
  if (grey.cols > options.detection_max_width_px) {
    scale = static_cast<double>(options.detection_max_width_px) / grey.cols;
    cv::resize(grey, detect, cv::Size(), scale, scale, cv::INTER_AREA);
  }
  std::vector<cv::Point2f> found;
  const int flags =
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(detect, board.inner_corners, found, flags)) return false;
  if (scale != 1.0) {
    // Pixel centres: x_full + 0.5 = (x_small + 0.5) / scale.
    for (cv::Point2f& p : found) {
      p.x = static_cast<float>((p.x + 0.5) / scale - 0.5);
      p.y = static_cast<float>((p.y + 0.5) / scale - 0.5);
    }
  }
  // The window must stay inside the squares next to a corner, the smallest one included.
  const int half_window =
      std::clamp(static_cast<int>(0.4 * SmallestSquarePx(found, board.inner_corners)), 2,
                 options.max_subpixel_half_window_px);
  cv::cornerSubPix(grey, found, cv::Size(half_window, half_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT,
                                    options.subpixel_max_iterations, options.subpixel_epsilon_px));
  *corners = std::move(found);
  return true;
}

}  // namespace pallet
