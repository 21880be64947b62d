#pragma once

// The locate pipeline's pocket stage: what each pocket's core shows of its void (the depth
// stage's points, the images through the face plane) and the probe for a surface close behind
// the face that blocks it. Its options are PocketDetectionOptions' void_* and probe ones.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/pose.h"
#include "pallet/core/rectified_camera.h"
#include "pallet/locate/face_template.h"
#include "pallet/locate/photo_evidence.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/point_cloud.h"

namespace pallet {

namespace locate {

// Whether `r` shows a surface off the plane: at least void_min_residual_ratio times the
// reference's ratio (at least 1) and at least min_unrelated_share of what unrelated pixels give
// (PocketDetectionOptions).
bool OffPlane(const PocketDetectionOptions& o, const PlaneResidual& r, double reference_ratio);

// What a pocket's core (inset by pocket_inset_mm) shows, sampled every void_sample_px pixels:
// depth-stage points seen through the face (at least void_depth_mm behind it) or on it (within
// on_plane_mm), and with `photo`, for the pixels without one, the images' verdict through the
// face plane (JudgeVoid), the core's brightness and the images' disagreement through the
// plane over it.
struct PocketVoid {
  int samples = 0, through = 0, on_plane = 0, photo_off = 0, photo_on = 0;
  double mean_grey = 0.0;  // of the core in the left image, on the 8-bit scale
  PlaneResidual residual;
  int Evidence() const { return through + on_plane + photo_off + photo_on; }
  double VoidShare() const {
    return Evidence() > 0 ? static_cast<double>(through + photo_off) / Evidence() : 0.0;
  }
  double EvidenceShare() const {
    return samples > 0 ? static_cast<double>(Evidence()) / samples : 0.0;
  }
  // Of all samples, those shown on the face plane.
  double OnPlaneShare() const {
    return samples > 0 ? static_cast<double>(on_plane + photo_on) / samples : 0.0;
  }
};
PocketVoid ExaminePocket(const PocketDetectionOptions& options, double on_plane_mm,
                         const Camera& camera, const OrganizedCloud& cloud,
                         const PhotoEvidence* photo, const VoidTest& test, const Pose& pose,
                         const FaceRect& pocket);

// The share of the pocket's core (its rectangle on the face inset by options.pocket_inset_mm)
// that shows a textured surface between void_depth_mm and blocked_depth_mm behind the face.
double BlockedPocketShare(const PocketDetectionOptions& options, const Camera& camera,
                          const cv::Mat& left, const cv::Mat& right, cv::Range rows,
                          const Pose& camera_from_pallet, const FaceRect& pocket);

}  // namespace locate
}  // namespace pallet
