#include "pallet/stereo/stereo_matcher.h"

#include <algorithm>
#include <chrono>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/core/error.h"
#include "pallet/core/image_io.h"

#include "../core/require.h"
#include "../core/side_by_side.h"
#include "../core/steady_clock.h"

namespace pallet {
namespace {

// Rows beyond those the search reads that are set to the nearest of them (RepeatEdgeRows).
constexpr int kRepeatedRows = 16;

// Sets up to `count` rows above and below `rows` of `image` to its first and last row.
void RepeatEdgeRows(cv::Range rows, int count, cv::Mat* image) {
  if (rows.empty()) return;
  for (int k = 1; k <= count; ++k) {
    if (rows.start - k >= 0) image->row(rows.start).copyTo(image->row(rows.start - k));
    if (rows.end - 1 + k < image->rows) {
      image->row(rows.end - 1).copyTo(image->row(rows.end - 1 + k));
    }
  }
}

}  // namespace

void StereoOptions::Check() const {
  window.Check();
  disparity.Check();
  Require(input_full_scale_grey == 0.0 ||
              (input_full_scale_grey >= 255.0 && input_full_scale_grey <= 65535.0),
          "stereo: input_full_scale_grey must be 0 (inferred) or in [255, 65535]");
}

StereoMatcher::StereoMatcher(const StereoRig& rig, const StereoOptions& options,
                             const EnvelopeOptions& envelope)
    : rig_(rig), options_(options), envelope_(envelope) {
  rig_.Check();
  options_.Check();
  envelope_.Check();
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
    source_left_ = SourceRects(map_left_x_, map_left_y_, rig_.image_size);
    source_right_ = SourceRects(map_right_x_, map_right_y_, rig_.image_size);
  }
}

// For each rectified row, the raw pixels its remap reads: the bounding box of the map's
// coordinates inside the image, widened by the bilinear neighbour (empty when none is inside).
std::vector<cv::Rect> StereoMatcher::SourceRects(const cv::Mat& map_x, const cv::Mat& map_y,
                                                 cv::Size size) {
  std::vector<cv::Rect> rects(map_x.rows);
  const cv::Rect image(0, 0, size.width, size.height);
  for (int r = 0; r < map_x.rows; ++r) {
    const float* xs = map_x.ptr<float>(r);
    const float* ys = map_y.ptr<float>(r);
    float x0 = 1e30f, x1 = -1e30f, y0 = 1e30f, y1 = -1e30f;
    for (int c = 0; c < map_x.cols; ++c) {
      if (xs[c] < -1 || ys[c] < -1 || xs[c] > size.width || ys[c] > size.height) continue;
      x0 = std::min(x0, xs[c]);
      x1 = std::max(x1, xs[c]);
      y0 = std::min(y0, ys[c]);
      y1 = std::max(y1, ys[c]);
    }
    if (x1 < x0) continue;
    const int left = static_cast<int>(std::floor(x0)) - 1;
    const int top = static_cast<int>(std::floor(y0)) - 1;
    rects[r] = cv::Rect(left, top, static_cast<int>(std::ceil(x1)) + 3 - left,
                        static_cast<int>(std::ceil(y1)) + 3 - top) &
               image;
  }
  return rects;
}

cv::Mat StereoMatcher::RectifiedLeft(const cv::Mat& left) const {
  if (!needs_remap_) return left.clone();
  cv::Mat out;
  cv::remap(left, out, map_left_x_, map_left_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

StereoResult StereoMatcher::Run(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                const Eigen::Vector3d& expected) const {
  return Run(left, right, side, expected, options_.window, envelope_);
}

bool StereoMatcher::Rectify(const cv::Mat& left, const cv::Mat& right, cv::Range rows,
                            cv::Mat* left_grey, cv::Mat* right_grey, std::string* error) const {
  if (!unit_error_.empty()) {
    *error = unit_error_;
    return false;
  }
  if (left.empty() || right.empty()) {
    *error = "an image is empty";
    return false;
  }
  if (left.size() != right.size()) {
    std::ostringstream m;
    m << "the left image is " << left.cols << "x" << left.rows << " but the right one is "
      << right.cols << "x" << right.rows;
    *error = m.str();
    return false;
  }
  if (left.size() != rig_.image_size) {
    std::ostringstream m;
    m << "the images are " << left.cols << "x" << left.rows << " but the rig is calibrated for "
      << rig_.image_size.width << "x" << rig_.image_size.height;
    *error = m.str();
    return false;
  }
  if (!CheckFullScale(left, error)) return false;
  rows = rows & cv::Range(0, rig_.image_size.height);
  const cv::Rect band(0, rows.start, rig_.image_size.width, std::max(0, rows.size()));
  left_grey->create(rig_.image_size, CV_32F);
  right_grey->create(rig_.image_size, CV_32F);
  if (band.empty()) return true;
  try {
    // The two images side by side.
    auto one = [&](const cv::Mat& image, const cv::Mat& map_x, const cv::Mat& map_y,
                   const std::vector<cv::Rect>& sources, cv::Mat grey) {
      if (needs_remap_) {
        // Only the raw pixels the band's remap reads are converted (into a full-size frame at
        // their place, the rest left unset and never read); then the band is remapped.
        cv::Rect source;
        for (int r = band.y; r < band.y + band.height; ++r) source |= sources[r];
        cv::Mat raw_grey(image.size(), CV_32F);
        if (!source.empty()) {
          cv::Mat part = raw_grey(source);
          ToGreyFloat(image(source), &part);
        }
        cv::remap(raw_grey, grey(band), map_x(band), map_y(band), cv::INTER_LINEAR,
                  cv::BORDER_CONSTANT);
      } else {
        cv::Mat grey_band = grey(band);  // written in place
        ToGreyFloat(image(band), &grey_band);
      }
      // A filter that reads a few rows beyond the filled ones (a Gaussian's or a Sobel's support,
      // a block's half at their edge) sees the nearest filled row repeated there, not whatever
      // the unset rows hold: the beam's smoothed images and the volume's gradients read them, and
      // a frame's result changed from one run to the next.
      RepeatEdgeRows(rows, kRepeatedRows, &grey);
    };
    SideBySide([&] { one(left, map_left_x_, map_left_y_, source_left_, *left_grey); },
               [&] { one(right, map_right_x_, map_right_y_, source_right_, *right_grey); });
  } catch (const InputError& e) {
    *error = e.what();
    return false;
  }
  return CheckLevels(*left_grey, *right_grey, rows, error);
}

bool StereoMatcher::CheckFullScale(const cv::Mat& image, std::string* error) const {
  const double declared = options_.input_full_scale_grey;
  if (declared == 0.0 || image.depth() == CV_16U || declared == 255.0) return true;
  std::ostringstream m;
  m << "the images are 8-bit but the input's full scale is set to " << declared
    << " grey levels (stereo.input_full_scale_grey: 255 or 0 for 8-bit input)";
  *error = m.str();
  return false;
}

bool StereoMatcher::CheckLevels(const cv::Mat& left_grey, const cv::Mat& right_grey, cv::Range rows,
                                std::string* error) const {
  const double declared = options_.input_full_scale_grey;
  if (declared == 0.0 || rows.empty()) return true;
  double lo = 0, left_hi = 0, right_hi = 0;
  cv::minMaxLoc(left_grey.rowRange(rows), &lo, &left_hi);
  cv::minMaxLoc(right_grey.rowRange(rows), &lo, &right_hi);
  const double hi = std::max(left_hi, right_hi);
  // (Half a level of slack: the grey conversion of colour rounds.)
  if (hi <= declared + 0.5) return true;
  std::ostringstream m;
  m << "the " << (left_hi >= right_hi ? "left" : "right") << " image has a grey level of " << hi
    << ", above the input's full scale of " << declared
    << " (stereo.input_full_scale_grey: a sensor whose levels fill the 16-bit word is 65535)";
  *error = m.str();
  return false;
}

StereoResult StereoMatcher::Run(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                const Eigen::Vector3d& expected,
                                const SearchWindowOptions& window_options,
                                const EnvelopeOptions& envelope) const {
  StereoResult result;
  auto fail = [&result](const std::string& message) {
    result.ok = false;
    result.message = message;
    return result;
  };
  std::string error;
  // (The frame's checks first: a frame of the wrong size gets that message, not the window's.)
  cv::Mat left_grey, right_grey;
  if (!Rectify(left, right, cv::Range(0, 0), &left_grey, &right_grey, &error)) return fail(error);
  if (!ComputeSearchWindow(window_options, envelope, rectification_, rig_.image_size, side,
                           expected, &result.window, &error)) {
    return fail(error);
  }

  // Grey float images of the rows the search reads, rectified where the rig needs it; the
  // other rows are left unset.
  auto start = SteadyClock::now();
  const cv::Range rows = RowsRead(options_.disparity, result.window.roi_px, rig_.image_size.height);
  if (!Rectify(left, right, rows, &left_grey, &right_grey, &error)) return fail(error);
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
  result.ok = true;
  return result;
}

}  // namespace pallet
