#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pallet/core/stereo_rig.h"

namespace pallet {

// A printed chessboard as the calibration sees it: the number of inner corners along a row and
// along a column, and the side of a square.
struct CalibrationBoard {
  cv::Size inner_corners = cv::Size(9, 6);
  double square_m = 0.025;

  // Throws std::invalid_argument unless both counts are at least 2 and the square is positive.
  void Check() const;
};

// How the inner corners of a board are found in one image: cv::findChessboardCorners on a copy
// no wider than `detection_max_width_px` (large frames are scaled down for speed), then
// cv::cornerSubPix at full resolution with a window that fits inside the smallest square seen, at
// most 2 * `max_subpixel_half_window_px` + 1 wide: on large squares a longer stretch of each edge
// averages out more of the pixels' sampling and noise (10 against 7 takes the corners' RMS error
// on the rendered HD720 views from 0.083 to 0.080 px).
struct CornerDetectionOptions {
  int detection_max_width_px = 1280;
  int max_subpixel_half_window_px = 10;
  int subpixel_max_iterations = 100;
  double subpixel_epsilon_px = 1e-4;
  // OpenCV's detector can take a minute on an image whose board has more squares than asked
  // for (a wrong --board): an image not done within this is skipped as "board not found" (its
  // search finishes on its own thread while the next views are searched, and is waited for at
  // the end), and after max_timeouts such images with no board found anywhere yet the remaining
  // views are not searched: a wrong --board costs about one search, not one per view. 0 or
  // less: no bound.
  double max_seconds_per_image = 5.0;
  int max_timeouts = 3;

  void Check() const;
};

// One stereo view of the board: the two raw images (grey or colour, 8 or 16 bit) and the names
// the report gives them (file names, usually).
struct CalibrationView {
  std::string left_name;
  std::string right_name;
  cv::Mat left;
  cv::Mat right;
};

enum class DistortionModel {
  kPlumbBob,  // k1 k2 p1 p2 k3
  kRational,  // k1 k2 p1 p2 k3 k4 k5 k6
};

// The options of the chessboard stereo calibration. Every threshold a technician may need to
// tune is here; the warnings' thresholds only decide what is said, not what is computed.
struct StereoCalibrationOptions {
  CalibrationBoard board;
  CornerDetectionOptions detection;
  DistortionModel distortion_model = DistortionModel::kPlumbBob;

  // Known intrinsics: when set, `fixed_intrinsics` gives both cameras' K and distortion (its R, T
  // are ignored) and only the pose between the cameras is estimated.
  bool fix_intrinsics = false;
  StereoRig fixed_intrinsics;

  // After the pair is solved with each camera's own intrinsics fixed, all parameters are refined
  // together (cv::stereoCalibrate without CALIB_FIX_INTRINSIC).
  bool joint_refinement = true;

  // Fewer usable views than this is a failure (the result's status says so).
  int min_views = 8;
  // A view is an outlier when its RMS reprojection error exceeds both `outlier_min_rms_px` and
  // `outlier_median_factor` times the median view's; outliers are dropped and the pair re-solved,
  // at most `max_outlier_passes` times, never below `min_views`.
  double outlier_min_rms_px = 0.3;
  double outlier_median_factor = 3.0;
  int max_outlier_passes = 3;

  // Coverage: the image is divided into `coverage_cells_x` by `coverage_cells_y` cells; a cell is
  // covered when a corner of a used view falls in it.
  int coverage_cells_x = 8;
  int coverage_cells_y = 6;

  // Warnings.
  int recommended_views = 15;
  double min_coverage_fraction = 0.6;       // of all cells
  double min_edge_coverage_fraction = 0.5;  // of the cells along the image's border
  double min_board_area_fraction = 0.01;    // of the image, for the board's corner hull
  double max_board_tilt_deg = 50.0;         // between the board's normal and the optical axis
  double min_largest_tilt_deg = 15.0;       // some views should tilt the board at least this
  double max_rms_px = 0.5;
  double max_epipolar_rms_px = 0.3;

  // Throws std::invalid_argument with a sentence for the user.
  void Check() const;
};

// One view as the calibration used it. Errors are RMS in pixels over the view's corners and both
// cameras (the pair's model: the left pose and R, T); NaN where not computed.
struct CalibrationViewResult {
  std::string left_name;
  std::string right_name;
  bool found_left = false;
  bool found_right = false;
  bool timed_out = false;  // a search ran out of CornerDetectionOptions::max_seconds_per_image
  bool used = false;
  bool outlier = false;
  double rms_px = 0.0;
  double epipolar_rms_px = 0.0;
  double board_area_fraction = 0.0;
  double board_tilt_deg = 0.0;
  double board_distance_m = 0.0;
  std::vector<cv::Point2f> left_corners;
  std::vector<cv::Point2f> right_corners;
};

enum class CalibrationStatus {
  kOk,
  kTooFewViews,   // fewer usable views than StereoCalibrationOptions::min_views
  kSolverFailed,  // OpenCV's solver returned non-finite numbers or threw
};

std::string ToString(CalibrationStatus status);

struct Coverage {
  // Fractions of all cells and of the border cells with at least one corner, in the camera that
  // covers less.
  double fraction = 0.0;
  double edge_fraction = 0.0;
  // A picture per camera: covered cells tinted green, empty ones red, the corners drawn (BGR,
  // image size).
  cv::Mat left_picture;
  cv::Mat right_picture;
};

struct StereoCalibrationResult {
  CalibrationStatus status = CalibrationStatus::kOk;
  std::string message;
  StereoRig rig;
  double rms_px = 0.0;       // the pair's RMS reprojection error (cv::stereoCalibrate)
  double left_rms_px = 0.0;  // each camera's own calibration (plumb-bob when jointly refined)
  double right_rms_px = 0.0;
  double epipolar_rms_px = 0.0;  // vertical disparity of corresponding corners after rectifying
  double baseline_m = 0.0;
  int used_views = 0;
  std::vector<CalibrationViewResult> views;
  Coverage coverage;
  // Sentences a technician can act on.
  std::vector<std::string> warnings;

  bool ok() const { return status == CalibrationStatus::kOk; }
};

// Finds the board's inner corners in `image` at sub-pixel precision, row by row. Returns false
// when the board is not found. Throws InputError for an empty image or an unsupported type.
bool FindBoardCorners(const CornerDetectionOptions& options, const CalibrationBoard& board,
                      const cv::Mat& image, std::vector<cv::Point2f>* corners);

// Calibrates a stereo pair from chessboard views: corners, each camera, the pair, outlier
// rejection, rectification, errors, coverage, warnings. Throws std::invalid_argument for bad
// options and InputError when the views' images differ in size or are empty; too few usable views
// is a result with kTooFewViews.
StereoCalibrationResult CalibrateStereo(const StereoCalibrationOptions& options,
                                        const std::vector<CalibrationView>& views);

// The check of an existing rig on fresh views: the rectified epipolar error and the board's
// square size measured by triangulating the corners with the rig, against the true square.
struct CalibrationCheckOptions {
  CalibrationBoard board;
  CornerDetectionOptions detection;
  int min_views = 3;
  double max_epipolar_rms_px = 0.3;
  // |measured square / true square - 1|, in percent; a 1% error of baseline or focal length is a
  // 1% scale error.
  double max_scale_error_percent = 0.4;

  void Check() const;
};

struct CalibrationCheckResult {
  CalibrationStatus status = CalibrationStatus::kOk;
  std::string message;
  bool passed = false;
  double epipolar_rms_px = 0.0;
  double measured_square_m = 0.0;
  double scale_error_percent = 0.0;  // signed: positive when the board measures too large
  int used_views = 0;
  std::vector<CalibrationViewResult> views;  // rms_px is NaN here
  std::vector<std::string> failures;         // which threshold failed, in words

  bool ok() const { return status == CalibrationStatus::kOk; }
};

CalibrationCheckResult CheckStereoCalibration(const CalibrationCheckOptions& options,
                                              const StereoRig& rig,
                                              const std::vector<CalibrationView>& views);

}  // namespace pallet
