#include "pallet/stereo/stereo_matcher.h"

#include <chrono>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/core/error.h"
#include "pallet/core/image_io.h"

#include "../core/side_by_side.h"

namespace pallet {

void StereoOptions::Check() const {
  window.Check();
  disparity.Check();
}

StereoMatcher::StereoMatcher(const StereoRig& rig, const StereoOptions& options)
    : rig_(rig), options_(options) {
  rig_.Check();
  options_.Check();
  unit_error_ = CheckRigUnits(rig_).error;
  rectification_ = rig_.ComputeRectification();
  needs_remap_ = !rig_.IsRectified();
  if (needs_remap_) {
    cv::initUndistortRectifyMap(rig_.left.K, rig_.left.distortion, rectification_.R1,
                                rectification_.P1, rig_.image_size, CV_32FC1, map_left_x_,
                                map_left_y_);
    cv::initUndistortRectifyMap(rig_.right.K, rig_.right.distortion, rectification_.R2,
                                rectification_.P2, rig_.image_size, CV_32FC1, map_right_x_,
                                map_right_y_);
  }
}

StereoResult StereoMatcher::Run(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                const Eigen::Vector3d& expected) const {
  return Run(left, right, side, expected, options_.window);
}

StereoResult StereoMatcher::Run(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                const Eigen::Vector3d& expected,
                                const SearchWindowOptions& window_options) const {
  StereoResult result;
  auto fail = [&result](const std::string& message) {
    result.status = Status::kBadInput;
    result.message = message;
    return result;
  };
  if (!unit_error_.empty()) return fail(unit_error_);
  if (left.empty() || right.empty()) return fail("an image is empty");
  if (left.size() != right.size()) {
    std::ostringstream m;
    m << "the left image is " << left.cols << "x" << left.rows << " but the right one is "
      << right.cols << "x" << right.rows;
    return fail(m.str());
  }
  if (left.size() != rig_.image_size) {
    std::ostringstream m;
    m << "the images are " << left.cols << "x" << left.rows << " but the rig is calibrated for "
      << rig_.image_size.width << "x" << rig_.image_size.height;
    return fail(m.str());
  }
  std::string error;
  if (!ComputeSearchWindow(window_options, rectification_, rig_.image_size, side, expected,
                           &result.window, &error)) {
    return fail(error);
  }

  // Grey float images of the rows the search reads, rectified where the rig needs it; the
  // other rows are left unset.
  auto start = SteadyClock::now();
  const cv::Range rows = RowsRead(options_.disparity, result.window.roi_px, rig_.image_size.height);
  const cv::Rect band(0, rows.start, rig_.image_size.width, rows.size());
  cv::Mat left_grey(rig_.image_size, CV_32F), right_grey(rig_.image_size, CV_32F);
  try {
    // The two images side by side.
    auto one = [&](const cv::Mat& image, const cv::Mat& map_x, const cv::Mat& map_y, cv::Mat grey) {
      if (needs_remap_) {
        // Remap reads raw pixels anywhere: convert the whole raw frame, remap only the band.
        cv::remap(ToGreyFloat(image), grey(band), map_x(band), map_y(band), cv::INTER_LINEAR,
                  cv::BORDER_CONSTANT);
      } else {
        cv::Mat grey_band = grey(band);  // written in place
        ToGreyFloat(image(band), &grey_band);
      }
    };
    SideBySide([&] { one(left, map_left_x_, map_left_y_, left_grey); },
               [&] { one(right, map_right_x_, map_right_y_, right_grey); });
  } catch (const InputError& e) {
    return fail(e.what());
  }
  result.timings.Add("rectify", MsSince(start));
  // (Kept when the depth stage fails too: the caller still judges the window's exposure.)
  result.left_rectified = left_grey;
  result.right_rectified = right_grey;
  result.rows_read = rows;
  result.left_rectified_roi = left_grey(result.window.roi_px);

  if (!ComputeDisparity(options_.disparity, left_grey, right_grey, result.window, &result.disparity,
                        &error)) {
    return fail(error);
  }
  for (const auto& stage : result.disparity.timings.stages_ms)
    result.timings.Add(stage.first, stage.second);

  start = SteadyClock::now();
  result.cloud = MakeOrganizedCloud(result.disparity, rectification_);
  result.timings.Add("cloud", MsSince(start));
  result.status = Status::kOk;
  return result;
}

}  // namespace pallet
