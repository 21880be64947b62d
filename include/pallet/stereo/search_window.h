#pragma once

#include <memory>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/envelope.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/model/eur_pallet.h"

namespace pallet {

// Where to look: from the expected centre of the face in the camera frame and the operating
// envelope (pallet misplacement, truck error, yaw: EnvelopeOptions, the pipeline's, given to
// ComputeSearchWindow), with a margin, the region of the rectified left image that can hold the
// face and the disparities it can have. Both can be overridden.
struct SearchWindowOptions {
  // The pallet the window is sized for and the localizer searches, the same for every stage:
  // null is StandardEurPallet(); a pallet of the same layout with other dimensions is another
  // model (EurPalletModel(EpalDimensions)), not a change of code.
  std::shared_ptr<const EurPalletModel> model;
  const EurPalletModel& Model() const { return model ? *model : StandardEurPallet(); }
  // Added around the envelope, on the face (lateral, vertical) and in depth.
  double margin_mm = 20.0;
  double depth_margin_mm = 20.0;
  // Overrides: a region of the rectified left image (used when its area is not zero) and a
  // disparity range (used when max > min).
  cv::Rect roi_override_px;
  double min_disparity_override_px = 0.0;
  double max_disparity_override_px = 0.0;
  // The most work a frame may ask for: the window's area and the width of its disparity range
  // (larger is bad input). The envelope asks for at most about 0.5 Mpx and 27 px (the short
  // side at 880 mm with a ZED's 1400 px focal length at FHD or 2K).
  int max_window_px = 1000000;
  double max_disparity_range_px = 64.0;

  void Check() const;  // throws std::invalid_argument
};

struct SearchWindow {
  cv::Rect roi_px;  // in the rectified left image
  double min_disparity_px = 0.0;
  double max_disparity_px = 0.0;
  double min_depth_m = 0.0;
  double max_depth_m = 0.0;
};

// The search window for a face of `side` expected at `expected_face_center_m` (camera frame).
// Returns false with a sentence in `*error` when the window does not fit: the expected face is
// behind the camera, the window lies outside the image, the disparity range cannot hold the
// expected depth, or the window or its disparity range exceeds the options' limits.
bool ComputeSearchWindow(const SearchWindowOptions& options, const EnvelopeOptions& envelope,
                         const Rectification& rectification, cv::Size image_size, PalletSide side,
                         const Eigen::Vector3d& expected_face_center_m, SearchWindow* window,
                         std::string* error);

// The default expected face centre: (0, 0, nominal distance of the side).
Eigen::Vector3d DefaultExpectedFaceCenter(const EnvelopeOptions& envelope, PalletSide side);

}  // namespace pallet
