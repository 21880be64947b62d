// Chessboard stereo calibration and its check: corners in every view, each camera
// (cv::calibrateCamera), the pair (cv::stereoCalibrate with the intrinsics fixed, then jointly),
// outlier views dropped and the pair re-solved, rectification, errors, coverage and warnings.
#include "pallet/calib/stereo_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/text.h"
#include "calibration_views.h"
#include "pallet/core/error.h"

namespace pallet {
namespace {

using calibration_internal::BoardSizeHint;
using calibration_internal::DetectViews;
using calibration_internal::NotFoundNames;
using calibration_internal::TimeoutNote;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDegreesPerRadian = 180.0 / CV_PI;

// "a, b and c", at most `max_names` names and then "and N more".
std::string NameList(const std::vector<std::string>& names, size_t max_names = 6) {
  std::string text;
  const size_t shown = std::min(names.size(), max_names);
  for (size_t i = 0; i < shown; ++i) {
    if (i > 0) text += (i + 1 == shown && shown == names.size()) ? " and " : ", ";
    text += names[i];
  }
  if (shown < names.size()) text += " and " + std::to_string(names.size() - shown) + " more";
  return text;
}

std::string ViewName(const CalibrationViewResult& view) {
  return view.left_name == view.right_name ? view.left_name
                                           : view.left_name + " / " + view.right_name;
}

std::vector<cv::Point3f> BoardCorners(const CalibrationBoard& board) {
  std::vector<cv::Point3f> corners;
  for (int y = 0; y < board.inner_corners.height; ++y) {
    for (int x = 0; x < board.inner_corners.width; ++x) {
      corners.emplace_back(static_cast<float>(x * board.square_m),
                           static_cast<float>(y * board.square_m), 0.0f);
    }
  }
  return corners;
}
// The corners of both images of a view undistorted into the rectified cameras.
void RectifyCorners(const StereoRig& rig, const Rectification& rect,
                    const CalibrationViewResult& view, std::vector<cv::Point2f>* left,
                    std::vector<cv::Point2f>* right) {
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12);
  cv::undistortPoints(view.left_corners, *left, rig.left.K, rig.left.distortion, rect.R1, rect.P1,
                      criteria);
  cv::undistortPoints(view.right_corners, *right, rig.right.K, rig.right.distortion, rect.R2,
                      rect.P2, criteria);
}

// Sum of squared vertical disparities of a view's corners after rectification.
double EpipolarSquaredSum(const std::vector<cv::Point2f>& left,
                          const std::vector<cv::Point2f>& right) {
  double sum = 0.0;
  for (size_t i = 0; i < left.size(); ++i) sum += std::pow(left[i].y - right[i].y, 2);
  return sum;
}

// The board's pose in the left camera from its corners (for the tilt, the distance and the
// error of views the pair's solver did not see).
void BoardPose(const StereoRig& rig, const std::vector<cv::Point3f>& object,
               const std::vector<cv::Point2f>& left, cv::Vec3d* rvec, cv::Vec3d* tvec) {
  cv::solvePnP(object, left, rig.left.K, rig.left.distortion, *rvec, *tvec);
}

// RMS reprojection error of a view in both cameras with the board at (rvec, tvec) in the left
// camera and the right camera at (R, T).
double StereoViewRmsPx(const StereoRig& rig, const std::vector<cv::Point3f>& object,
                       const CalibrationViewResult& view, const cv::Vec3d& rvec,
                       const cv::Vec3d& tvec) {
  cv::Matx33d left_rotation;
  cv::Rodrigues(rvec, left_rotation);
  cv::Vec3d right_rvec;
  cv::Rodrigues(rig.R * left_rotation, right_rvec);
  const cv::Vec3d right_tvec = rig.R * tvec + rig.T;
  std::vector<cv::Point2f> left, right;
  cv::projectPoints(object, rvec, tvec, rig.left.K, rig.left.distortion, left);
  cv::projectPoints(object, right_rvec, right_tvec, rig.right.K, rig.right.distortion, right);
  double sum = 0.0;
  for (size_t i = 0; i < object.size(); ++i) {
    const cv::Point2f dl = left[i] - view.left_corners[i];
    const cv::Point2f dr = right[i] - view.right_corners[i];
    sum += dl.dot(dl) + dr.dot(dr);
  }
  return std::sqrt(sum / (2.0 * object.size()));
}

// Which cells of a `cells_x` by `cells_y` grid over the image hold a corner.
std::vector<bool> CoveredCells(const std::vector<const std::vector<cv::Point2f>*>& corner_lists,
                               cv::Size image_size, int cells_x, int cells_y) {
  std::vector<bool> covered(cells_x * cells_y, false);
  for (const std::vector<cv::Point2f>* corners : corner_lists) {
    for (const cv::Point2f& p : *corners) {
      const int cx = static_cast<int>(p.x * cells_x / image_size.width);
      const int cy = static_cast<int>(p.y * cells_y / image_size.height);
      if (cx >= 0 && cx < cells_x && cy >= 0 && cy < cells_y) covered[cy * cells_x + cx] = true;
    }
  }
  return covered;
}

cv::Mat CoveragePicture(const std::vector<bool>& covered,
                        const std::vector<const std::vector<cv::Point2f>*>& corner_lists,
                        cv::Size image_size, int cells_x, int cells_y) {
  cv::Mat picture(image_size, CV_8UC3, cv::Scalar(40, 40, 40));
  for (int cy = 0; cy < cells_y; ++cy) {
    for (int cx = 0; cx < cells_x; ++cx) {
      const cv::Point top_left(cx * image_size.width / cells_x, cy * image_size.height / cells_y);
      const cv::Point bottom_right((cx + 1) * image_size.width / cells_x - 1,
                                   (cy + 1) * image_size.height / cells_y - 1);
      const cv::Scalar colour =
          covered[cy * cells_x + cx] ? cv::Scalar(40, 120, 40) : cv::Scalar(40, 40, 150);
      cv::rectangle(picture, top_left, bottom_right, colour, cv::FILLED);
      cv::rectangle(picture, top_left, bottom_right, cv::Scalar(90, 90, 90), 1);
    }
  }
  const int radius = std::max(1, image_size.width / 640);
  for (const std::vector<cv::Point2f>* corners : corner_lists) {
    for (const cv::Point2f& p : *corners) {
      cv::circle(picture, cv::Point(cvRound(p.x), cvRound(p.y)), radius, cv::Scalar(255, 255, 255),
                 cv::FILLED);
    }
  }
  return picture;
}

void CoverageFractions(const std::vector<bool>& covered, int cells_x, int cells_y, double* fraction,
                       double* edge_fraction) {
  int all = 0, edge = 0, edge_cells = 0;
  for (int cy = 0; cy < cells_y; ++cy) {
    for (int cx = 0; cx < cells_x; ++cx) {
      const bool on_edge = cx == 0 || cy == 0 || cx == cells_x - 1 || cy == cells_y - 1;
      const bool is_covered = covered[cy * cells_x + cx];
      all += is_covered;
      if (on_edge) {
        ++edge_cells;
        edge += is_covered;
      }
    }
  }
  *fraction = static_cast<double>(all) / (cells_x * cells_y);
  *edge_fraction = static_cast<double>(edge) / edge_cells;
}

Coverage ComputeCoverage(const StereoCalibrationOptions& options,
                         const std::vector<CalibrationViewResult>& views, cv::Size image_size) {
  std::vector<const std::vector<cv::Point2f>*> left, right;
  for (const CalibrationViewResult& view : views) {
    if (!view.used) continue;
    left.push_back(&view.left_corners);
    right.push_back(&view.right_corners);
  }
  const int nx = options.coverage_cells_x, ny = options.coverage_cells_y;
  const std::vector<bool> left_cells = CoveredCells(left, image_size, nx, ny);
  const std::vector<bool> right_cells = CoveredCells(right, image_size, nx, ny);
  double left_fraction, left_edge, right_fraction, right_edge;
  CoverageFractions(left_cells, nx, ny, &left_fraction, &left_edge);
  CoverageFractions(right_cells, nx, ny, &right_fraction, &right_edge);
  Coverage coverage;
  coverage.fraction = std::min(left_fraction, right_fraction);
  coverage.edge_fraction = std::min(left_edge, right_edge);
  coverage.left_picture = CoveragePicture(left_cells, left, image_size, nx, ny);
  coverage.right_picture = CoveragePicture(right_cells, right, image_size, nx, ny);
  return coverage;
}

bool IsFinite(const cv::Mat& m) { return cv::checkRange(m); }

// One solve of the pair from the views in `used`. Returns false (with a message) when OpenCV
// fails; fills the rig, the RMS errors and each used view's RMS.
bool SolvePair(const StereoCalibrationOptions& options, const std::vector<cv::Point3f>& object,
               const std::vector<CalibrationViewResult>& views, const std::vector<size_t>& used,
               cv::Size image_size, StereoCalibrationResult* result,
               std::vector<double>* view_rms_px) {
  std::vector<std::vector<cv::Point3f>> object_points(used.size(), object);
  std::vector<std::vector<cv::Point2f>> left_points, right_points;
  for (size_t index : used) {
    left_points.push_back(views[index].left_corners);
    right_points.push_back(views[index].right_corners);
  }
  const int model_flags =
      options.distortion_model == DistortionModel::kRational ? cv::CALIB_RATIONAL_MODEL : 0;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10);

  cv::Mat K1, D1, K2, D2;
  try {
    if (options.fix_intrinsics) {
      K1 = cv::Mat(options.fixed_intrinsics.left.K).clone();
      K2 = cv::Mat(options.fixed_intrinsics.right.K).clone();
      D1 = cv::Mat(options.fixed_intrinsics.left.distortion, true).reshape(1, 1);
      D2 = cv::Mat(options.fixed_intrinsics.right.distortion, true).reshape(1, 1);
      if (D1.empty()) D1 = cv::Mat::zeros(1, 5, CV_64F);
      if (D2.empty()) D2 = cv::Mat::zeros(1, 5, CV_64F);
      result->left_rms_px = result->right_rms_px = kNaN;
    } else {
      // With joint refinement the rational model starts from the plumb-bob cameras (k4..k6 at
      // 0) and is fitted in the joint solve only: each camera's own rational fit tends to nearly
      // cancelling coefficients (k1 and k4 above 1) that the pair's pose search cannot undistort
      // through, and the pair then lands tens of pixels off.
      const int camera_flags = options.joint_refinement ? 0 : model_flags;
      std::vector<cv::Mat> rvecs, tvecs;
      result->left_rms_px = cv::calibrateCamera(object_points, left_points, image_size, K1, D1,
                                                rvecs, tvecs, camera_flags, criteria);
      result->right_rms_px = cv::calibrateCamera(object_points, right_points, image_size, K2, D2,
                                                 rvecs, tvecs, camera_flags, criteria);
    }
    cv::Mat R, T, E, F, per_view;
    result->rms_px =
        cv::stereoCalibrate(object_points, left_points, right_points, K1, D1, K2, D2, image_size, R,
                            T, E, F, per_view, cv::CALIB_FIX_INTRINSIC, criteria);
    if (options.joint_refinement && !options.fix_intrinsics) {
      // The joint solve starts at the pair above, so it can only lower the error; where it does
      // not (the rational model's nearly cancelling coefficients can send it far off), the pair
      // with each camera's own intrinsics is kept.
      cv::Mat joint_K1 = K1.clone(), joint_D1 = D1.clone(), joint_K2 = K2.clone(),
              joint_D2 = D2.clone(), joint_R = R.clone(), joint_T = T.clone(), joint_E, joint_F,
              joint_per_view;
      if (model_flags & cv::CALIB_RATIONAL_MODEL) {
        joint_D1 = cv::Mat::zeros(1, 8, CV_64F);
        joint_D2 = cv::Mat::zeros(1, 8, CV_64F);
        D1.reshape(1, 1).colRange(0, 5).copyTo(joint_D1.colRange(0, 5));
        D2.reshape(1, 1).colRange(0, 5).copyTo(joint_D2.colRange(0, 5));
      }
      const double joint_rms_px = cv::stereoCalibrate(
          object_points, left_points, right_points, joint_K1, joint_D1, joint_K2, joint_D2,
          image_size, joint_R, joint_T, joint_E, joint_F, joint_per_view,
          cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_USE_EXTRINSIC_GUESS | model_flags, criteria);
      if (joint_rms_px <= result->rms_px && IsFinite(joint_K1) && IsFinite(joint_K2) &&
          IsFinite(joint_D1) && IsFinite(joint_D2) && IsFinite(joint_R) && IsFinite(joint_T)) {
        result->rms_px = joint_rms_px;
        K1 = joint_K1;
        D1 = joint_D1;
        K2 = joint_K2;
        D2 = joint_D2;
        R = joint_R;
        T = joint_T;
        per_view = joint_per_view;
      }
    }
    if (!std::isfinite(result->rms_px) || !IsFinite(K1) || !IsFinite(K2) || !IsFinite(D1) ||
        !IsFinite(D2) || !IsFinite(R) || !IsFinite(T)) {
      result->status = CalibrationStatus::kSolverFailed;
      result->message =
          "the solver returned non-finite values; take views with the board "
          "spread over the image and tilted";
      return false;
    }
    StereoRig& rig = result->rig;
    rig.image_size = image_size;
    rig.left.K = cv::Matx33d(K1);
    rig.right.K = cv::Matx33d(K2);
    rig.left.distortion.assign(D1.begin<double>(), D1.end<double>());
    rig.right.distortion.assign(D2.begin<double>(), D2.end<double>());
    rig.R = cv::Matx33d(R);
    rig.T = cv::Vec3d(T.at<double>(0), T.at<double>(1), T.at<double>(2));
    view_rms_px->clear();
    for (int i = 0; i < per_view.rows; ++i) {
      const double l = per_view.at<double>(i, 0), r = per_view.at<double>(i, 1);
      view_rms_px->push_back(std::sqrt((l * l + r * r) / 2.0));
    }
  } catch (const cv::Exception& e) {
    result->status = CalibrationStatus::kSolverFailed;
    result->message = std::string("OpenCV's calibration failed: ") + e.what();
    return false;
  }
  return true;
}

void AddWarnings(const StereoCalibrationOptions& options, StereoCalibrationResult* result) {
  std::vector<std::string>& warnings = result->warnings;
  const std::vector<std::string> not_found = NotFoundNames(result->views);
  if (!not_found.empty()) {
    warnings.push_back("the board was not found in " + NameList(not_found, 10) +
                       "; those views were skipped (keep the whole board, margin included, "
                       "in both images)");
  }
  const std::string late = TimeoutNote(options.detection, result->views);
  if (!late.empty()) warnings.push_back(late.substr(2));
  std::vector<std::string> outliers, small, tilted;
  double largest_tilt_deg = 0.0;
  for (const CalibrationViewResult& view : result->views) {
    if (view.outlier) outliers.push_back(ViewName(view) + " (" + Fixed(view.rms_px, 2) + " px)");
    if (!view.used) continue;
    if (view.board_area_fraction < options.min_board_area_fraction) small.push_back(ViewName(view));
    if (view.board_tilt_deg > options.max_board_tilt_deg) tilted.push_back(ViewName(view));
    largest_tilt_deg = std::max(largest_tilt_deg, view.board_tilt_deg);
  }
  if (!outliers.empty()) {
    warnings.push_back("dropped as outliers by their reprojection error: " + NameList(outliers) +
                       " (blur, glare or a bent board?)");
  }
  if (result->used_views < options.recommended_views) {
    warnings.push_back("only " + std::to_string(result->used_views) +
                       " usable views; take at least " + std::to_string(options.recommended_views) +
                       ", with the board in every part of the image");
  }
  if (result->coverage.fraction < options.min_coverage_fraction) {
    warnings.push_back("the corners cover only " + Fixed(100.0 * result->coverage.fraction, 0) +
                       "% of the image; move the board into the empty (red) cells of the "
                       "coverage picture");
  }
  if (result->coverage.edge_fraction < options.min_edge_coverage_fraction) {
    warnings.push_back("the corners reach only " +
                       Fixed(100.0 * result->coverage.edge_fraction, 0) +
                       "% of the cells along the image's edges; hold the board near the edges "
                       "and corners of both images, where the lens distortion is strongest");
  }
  if (!small.empty()) {
    warnings.push_back("the board is small in " + NameList(small) + " (under " +
                       Fixed(100.0 * options.min_board_area_fraction, 0) +
                       "% of the image); bring it closer or use a larger board");
  }
  if (!tilted.empty()) {
    warnings.push_back("the board is tilted more than " + Fixed(options.max_board_tilt_deg, 0) +
                       " degrees in " + NameList(tilted) +
                       "; corners that steep are imprecise, tilt it less");
  }
  if (result->used_views > 0 && largest_tilt_deg < options.min_largest_tilt_deg) {
    warnings.push_back("no view tilts the board by more than " + Fixed(largest_tilt_deg, 0) +
                       " degrees; tilt it by 20 to 40 degrees in some views so the focal length "
                       "is well determined");
  }
  if (result->rms_px > options.max_rms_px) {
    warnings.push_back("the reprojection error is " + Fixed(result->rms_px, 2) + " px (over " +
                       Fixed(options.max_rms_px, 2) +
                       " px); check the board is flat and the images sharp");
  }
  if (result->epipolar_rms_px > options.max_epipolar_rms_px) {
    warnings.push_back("the rectified epipolar error is " + Fixed(result->epipolar_rms_px, 2) +
                       " px (over " + Fixed(options.max_epipolar_rms_px, 2) +
                       " px); the cameras may have moved while the views were taken");
  }
}

}  // namespace

std::string ToString(CalibrationStatus status) {
  switch (status) {
    case CalibrationStatus::kOk:
      return "ok";
    case CalibrationStatus::kTooFewViews:
      return "too few views";
    case CalibrationStatus::kSolverFailed:
      return "solver failed";
  }
  return "unknown";
}

void StereoCalibrationOptions::Check() const {
  board.Check();
  detection.Check();
  if (fix_intrinsics) fixed_intrinsics.Check();
  if (min_views < 3) throw std::invalid_argument("min_views must be at least 3");
  if (!(outlier_min_rms_px > 0.0) || !(outlier_median_factor > 1.0) || max_outlier_passes < 0) {
    throw std::invalid_argument(
        "outlier rejection needs outlier_min_rms_px > 0, outlier_median_factor > 1 and "
        "max_outlier_passes >= 0");
  }
  if (coverage_cells_x < 3 || coverage_cells_y < 3) {
    throw std::invalid_argument("the coverage grid needs at least 3x3 cells");
  }
  if (!(max_rms_px > 0.0) || !(max_epipolar_rms_px > 0.0) || !(min_board_area_fraction >= 0.0) ||
      !(max_board_tilt_deg > 0.0)) {
    throw std::invalid_argument("the warning thresholds must be positive");
  }
}

void CalibrationCheckOptions::Check() const {
  board.Check();
  detection.Check();
  if (min_views < 1) throw std::invalid_argument("the check needs min_views >= 1");
  if (!(max_epipolar_rms_px > 0.0) || !(max_scale_error_percent > 0.0)) {
    throw std::invalid_argument("the check's thresholds must be positive");
  }
}

StereoCalibrationResult CalibrateStereo(const StereoCalibrationOptions& options,
                                        const std::vector<CalibrationView>& views) {
  options.Check();
  StereoCalibrationResult result;
  cv::Size image_size;
  result.views = DetectViews(options.detection, options.board, views, &image_size);
  if (options.fix_intrinsics && options.fixed_intrinsics.image_size != image_size) {
    throw InputError("the fixed intrinsics are for " +
                     std::to_string(options.fixed_intrinsics.image_size.width) + "x" +
                     std::to_string(options.fixed_intrinsics.image_size.height) +
                     " images but the views are " + std::to_string(image_size.width) + "x" +
                     std::to_string(image_size.height));
  }

  std::vector<size_t> used;
  for (size_t i = 0; i < result.views.size(); ++i) {
    if (result.views[i].found_left && result.views[i].found_right) used.push_back(i);
  }
  if (static_cast<int>(used.size()) < options.min_views) {
    result.status = CalibrationStatus::kTooFewViews;
    result.message = "the board was found in both images of " + std::to_string(used.size()) +
                     " of " + std::to_string(views.size()) +
                     " views; the calibration needs at least " + std::to_string(options.min_views);
    const std::vector<std::string> not_found = NotFoundNames(result.views);
    if (!not_found.empty()) result.message += " (not found in " + NameList(not_found, 10) + ")";
    result.message += TimeoutNote(options.detection, result.views);
    result.message += BoardSizeHint(options.detection, options.board, views, result.views);
    return result;
  }

  const std::vector<cv::Point3f> object = BoardCorners(options.board);
  std::vector<double> view_rms_px;
  for (int pass = 0;; ++pass) {
    if (!SolvePair(options, object, result.views, used, image_size, &result, &view_rms_px)) {
      return result;
    }
    for (size_t k = 0; k < used.size(); ++k) result.views[used[k]].rms_px = view_rms_px[k];
    if (pass >= options.max_outlier_passes) break;
    std::vector<double> sorted = view_rms_px;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double threshold = std::max(options.outlier_min_rms_px,
                                      options.outlier_median_factor * sorted[sorted.size() / 2]);
    std::vector<size_t> kept;
    for (size_t k = 0; k < used.size(); ++k) {
      if (view_rms_px[k] <= threshold) kept.push_back(used[k]);
    }
    if (kept.size() == used.size() || static_cast<int>(kept.size()) < options.min_views) break;
    for (size_t k = 0; k < used.size(); ++k) {
      if (view_rms_px[k] > threshold) result.views[used[k]].outlier = true;
    }
    used = kept;
  }
  for (size_t index : used) result.views[index].used = true;
  result.used_views = static_cast<int>(used.size());
  result.baseline_m = result.rig.BaselineM();

  // Errors and geometry of every view with the board in both images, with the final rig.
  const Rectification rect = result.rig.ComputeRectification();
  double epipolar_sum = 0.0;
  size_t epipolar_count = 0;
  const double image_area = static_cast<double>(image_size.area());
  const cv::Point3f board_centre(
      (options.board.inner_corners.width - 1) * 0.5f * static_cast<float>(options.board.square_m),
      (options.board.inner_corners.height - 1) * 0.5f * static_cast<float>(options.board.square_m),
      0.0f);
  for (CalibrationViewResult& view : result.views) {
    if (!view.found_left || !view.found_right) continue;
    std::vector<cv::Point2f> left, right;
    RectifyCorners(result.rig, rect, view, &left, &right);
    const double squared = EpipolarSquaredSum(left, right);
    view.epipolar_rms_px = std::sqrt(squared / left.size());
    if (view.used) {
      epipolar_sum += squared;
      epipolar_count += left.size();
    }
    cv::Vec3d rvec, tvec;
    BoardPose(result.rig, object, view.left_corners, &rvec, &tvec);
    if (!view.used) view.rms_px = StereoViewRmsPx(result.rig, object, view, rvec, tvec);
    cv::Matx33d rotation;
    cv::Rodrigues(rvec, rotation);
    view.board_tilt_deg = std::acos(std::min(1.0, std::abs(rotation(2, 2)))) * kDegreesPerRadian;
    view.board_distance_m =
        cv::norm(rotation * cv::Vec3d(board_centre.x, board_centre.y, 0.0) + tvec);
    std::vector<cv::Point2f> hull;
    cv::convexHull(view.left_corners, hull);
    view.board_area_fraction = cv::contourArea(hull) / image_area;
  }
  result.epipolar_rms_px = std::sqrt(epipolar_sum / std::max<size_t>(1, epipolar_count));
  result.coverage = ComputeCoverage(options, result.views, image_size);
  AddWarnings(options, &result);
  result.message = "calibrated from " + std::to_string(result.used_views) + " of " +
                   std::to_string(views.size()) + " views";
  return result;
}

CalibrationCheckResult CheckStereoCalibration(const CalibrationCheckOptions& options,
                                              const StereoRig& rig,
                                              const std::vector<CalibrationView>& views) {
  options.Check();
  rig.Check();
  CalibrationCheckResult result;
  cv::Size image_size;
  result.views = DetectViews(options.detection, options.board, views, &image_size);
  if (!views.empty() && image_size != rig.image_size) {
    throw InputError("the views are " + std::to_string(image_size.width) + "x" +
                     std::to_string(image_size.height) + " but the rig is for " +
                     std::to_string(rig.image_size.width) + "x" +
                     std::to_string(rig.image_size.height));
  }
  const Rectification rect = rig.ComputeRectification();
  const double focal = rect.FocalPx(), cx = rect.CxPx(), cy = rect.CyPx();
  const double baseline = rect.BaselineM();
  const cv::Size grid = options.board.inner_corners;

  double epipolar_sum = 0.0, distance_sum = 0.0;
  size_t epipolar_count = 0, distance_count = 0;
  for (CalibrationViewResult& view : result.views) {
    if (!view.found_left || !view.found_right) continue;
    std::vector<cv::Point2f> left, right;
    RectifyCorners(rig, rect, view, &left, &right);
    const double squared = EpipolarSquaredSum(left, right);
    view.epipolar_rms_px = std::sqrt(squared / left.size());
    // Triangulation in the rectified left camera: Z = f B / d.
    std::vector<cv::Vec3d> points;
    bool valid = true;
    for (size_t i = 0; i < left.size(); ++i) {
      const double disparity = left[i].x - right[i].x;
      if (!(disparity > 0.0)) valid = false;
      const double z = focal * baseline / disparity;
      const double v = 0.5 * (left[i].y + right[i].y);
      points.emplace_back((left[i].x - cx) * z / focal, (v - cy) * z / focal, z);
    }
    if (!valid) continue;  // a board behind the rig: the rig is wrong, the view says nothing
    view.used = true;
    ++result.used_views;
    epipolar_sum += squared;
    epipolar_count += left.size();
    // The board's scale: a similarity fit (Umeyama) of the board's corners to the triangulated
    // ones. Unlike the mean distance of neighbouring corners it is not biased up by the depth
    // noise of each corner.
    Eigen::Matrix3Xd model(3, points.size()), measured(3, points.size());
    for (int y = 0; y < grid.height; ++y) {
      for (int x = 0; x < grid.width; ++x) {
        const int i = y * grid.width + x;
        model.col(i) = Eigen::Vector3d(x, y, 0.0);
        measured.col(i) = Eigen::Vector3d(points[i][0], points[i][1], points[i][2]);
      }
    }
    const Eigen::Matrix4d similarity = Eigen::umeyama(model, measured, true);
    distance_sum += similarity.block<3, 1>(0, 0).norm();
    ++distance_count;
    view.board_distance_m = cv::norm(points[points.size() / 2]);
  }
  if (result.used_views < options.min_views) {
    result.status = CalibrationStatus::kTooFewViews;
    result.message = "the board was found in both images of " + std::to_string(result.used_views) +
                     " of " + std::to_string(views.size()) + " views; the check needs at least " +
                     std::to_string(options.min_views);
    const std::vector<std::string> not_found = NotFoundNames(result.views);
    if (!not_found.empty()) result.message += " (not found in " + NameList(not_found, 10) + ")";
    result.message += TimeoutNote(options.detection, result.views);
    result.message += BoardSizeHint(options.detection, options.board, views, result.views);
    return result;
  }
  result.epipolar_rms_px = std::sqrt(epipolar_sum / epipolar_count);
  result.measured_square_m = distance_sum / distance_count;
  result.scale_error_percent = 100.0 * (result.measured_square_m / options.board.square_m - 1.0);
  if (result.epipolar_rms_px > options.max_epipolar_rms_px) {
    result.failures.push_back("the rectified epipolar error is " +
                              Fixed(result.epipolar_rms_px, 3) + " px, over " +
                              Fixed(options.max_epipolar_rms_px, 3) + " px");
  }
  if (std::abs(result.scale_error_percent) > options.max_scale_error_percent) {
    result.failures.push_back(
        "the board's squares measure " + Fixed(result.measured_square_m * 1e3, 3) +
        " mm instead of " + Fixed(options.board.square_m * 1e3, 3) + " mm (" +
        Fixed(result.scale_error_percent, 2) + "%, over " +
        Fixed(options.max_scale_error_percent, 2) + "%): the baseline or the focal length is off");
  }
  result.passed = result.failures.empty();
  result.message = std::string(result.passed ? "passed" : "failed") + " on " +
                   std::to_string(result.used_views) + " of " + std::to_string(views.size()) +
                   " views";
  return result;
}

}  // namespace pallet
