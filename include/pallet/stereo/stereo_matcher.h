#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/status.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/stereo/disparity.h"
#include "pallet/stereo/point_cloud.h"
#include "pallet/stereo/search_window.h"

namespace pallet {

// The depth stage: a stereo frame (raw or rectified, grey or colour, 8 or 16 bit) to an
// organised metric point cloud of the pallet's neighbourhood.
struct StereoOptions {
  SearchWindowOptions window;
  DisparityOptions disparity;
  // The full scale of 16-bit input in grey levels: a 12-bit sensor's levels in 16-bit words,
  // 4095; one that shifts them to the word's top, 65535. What "saturated" is and the exposure's
  // figures on the 8-bit scale (the camera hints of locate, the beam and the volume) are read
  // on it. 0: inferred per frame as the smallest 2^n - 1 (n = 10 ... 16) that holds the
  // brightest level read, which takes a dim frame of a 12-bit sensor for a 10- or 11-bit one's
  // (its hint then asks for too little light). Else 255 to 65535; a 16-bit frame with a level
  // above it, or 8-bit input with it other than 255, is bad input.
  double input_full_scale_grey = 0.0;
  void Check() const;
};

struct StereoResult {
  bool ok = false;  // false: the frame cannot be used (bad input; the message says why)
  std::string message;
  SearchWindow window;
  DisparityMap disparity;
  OrganizedCloud cloud;
  // The rectified grey images (CV_32F, full size, in the input's grey units); only the rows in
  // rows_read are filled, and the 16 rows beyond each end of them repeat its row (a filter that
  // reads a little beyond them reads no unset memory); the other rows are unset.
  // left_rectified_roi is the window of the left one. Set once the images are rectified, also
  // when the depth stage then fails (a black or textureless window).
  cv::Mat left_rectified;
  cv::Mat right_rectified;
  cv::Range rows_read;
  cv::Mat left_rectified_roi;
  StageTimings timings;
};

// Built once per rig: it precomputes the rectification maps (when the rig is not already
// rectified) and remaps only the part of each frame that the search window needs.
class StereoMatcher {
 public:
  // `envelope`: where the pallet may be (the localizer's LocalizerOptions::envelope), which
  // sizes the search window.
  StereoMatcher(const StereoRig& rig, const StereoOptions& options,
                const EnvelopeOptions& envelope = EnvelopeOptions());

  const StereoRig& rig() const { return rig_; }
  const EnvelopeOptions& envelope() const { return envelope_; }
  const Rectification& rectification() const { return rectification_; }

  // `left` and `right` are the raw images of the rig (rectified images for a rectified rig).
  StereoResult Run(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                   const Eigen::Vector3d& expected_face_center_m) const;
  // The same with a search window's options and an envelope (a wider one) other than the
  // matcher's.
  StereoResult Run(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                   const Eigen::Vector3d& expected_face_center_m,
                   const SearchWindowOptions& window_options,
                   const EnvelopeOptions& envelope) const;

  // The grey float images (CV_32F, full size) of `rows` of the rectified frame, rectified where
  // the rig needs it; the 16 rows beyond each end of `rows` repeat its row (a filter reading a
  // little past them reads no unset memory), the other rows are left unset. Returns false with a
  // sentence in `*error` for frames it cannot use (empty, sizes other than the rig's, a rig in the
  // wrong units, an unsupported pixel type, levels that do not fit
  // StereoOptions::input_full_scale_grey).
  bool Rectify(const cv::Mat& left, const cv::Mat& right, cv::Range rows, cv::Mat* left_grey,
               cv::Mat* right_grey, std::string* error) const;

  // The whole rectified left image in `left`'s own pixel type and channels (for pictures: the
  // overlay), with the matcher's maps; a copy of `left` for a rectified rig.
  cv::Mat RectifiedLeft(const cv::Mat& left) const;

 private:
  // Against StereoOptions::input_full_scale_grey (where it is set): the input's pixel depth, and
  // the levels of the rows rectified (a level above it is bad input).
  bool CheckFullScale(const cv::Mat& image, std::string* error) const;
  bool CheckLevels(const cv::Mat& left_grey, const cv::Mat& right_grey, cv::Range rows,
                   std::string* error) const;

  StereoRig rig_;
  StereoOptions options_;
  EnvelopeOptions envelope_;
  Rectification rectification_;
  bool needs_remap_ = false;
  std::string unit_error_;  // CheckRigUnits' error: every frame is bad_input
  cv::Mat map_left_x_, map_left_y_, map_right_x_, map_right_y_;  // CV_32F, full size
  // Per rectified row, the raw pixels its remap reads (left and right camera).
  std::vector<cv::Rect> source_left_, source_right_;
  static std::vector<cv::Rect> SourceRects(const cv::Mat& map_x, const cv::Mat& map_y,
                                           cv::Size size);
};

}  // namespace pallet
