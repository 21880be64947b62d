#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "pallet/core/pose.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/locate/fork_adjustment.h"
#include "pallet/locate/localizer.h"
#include "pallet/locate/pose_filter.h"

namespace pallet {

// Reads truck_from_camera from a YAML or JSON file as OpenCV's FileStorage writes them: the key
// `truck_from_camera`, a 4x4 matrix (metres, row-major, last row 0 0 0 1). XML is not read.
// Throws InputError naming the file and what is wrong (missing key, wrong size, non-finite
// numbers, a rotation that is not orthonormal).
Pose ReadTruckFromCamera(const std::string& path);

// The same from the text of such a file; `source_name` names it in error messages.
Pose ParseTruckFromCamera(const std::string& text, const std::string& source_name);

// The result as the product's JSON (one line, no newline): status, message, pallets (pose,
// position, angles, sigma, score, pockets, fork_adjustment when `truck_from_camera` is given),
// timing_ms per stage and total.
std::string LocalizeJson(const LocalizeResult& result, const Pose* truck_from_camera = nullptr);

// The temporal filter's pose after a frame as JSON (one object, no newline): valid, and when it
// is, the pose, position_mm, angles, sigma, covariance, frames_used, frame_used, outlier,
// restarted and the event.
std::string FilteredPoseJson(const FilteredPose& filtered);

// The rectified left image of a frame, as the localizer saw it (a copy of `left` for a
// rectified rig), in the input's type.
cv::Mat RectifiedLeftImage(const StereoRig& rig, const cv::Mat& left);

// The overlay picture (8-bit BGR): the search window, the face and its parts, the pockets (red
// when blocked), the pose's axes, the refinement's edge points, a status line and an inset of the
// window's disparity, drawn on the rectified left image. `model`: the pallet the localizer
// searched (SearchWindowOptions::Model).
cv::Mat DrawOverlay(const cv::Mat& rectified_left, const LocalizeResult& result,
                    const Rectification& rectification,
                    const EurPalletModel& model = StandardEurPallet());

}  // namespace pallet
