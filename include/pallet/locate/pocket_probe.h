#pragma once

// The locate pipeline's pocket-probe stage: what each pocket's core shows of its void (the depth
// stage's points, the images through the face plane) and the probe for a surface close behind
// the face that blocks it (PocketProbeOptions).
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

// Each pocket's void (every detection, before it is a face) and the probe for a surface close
// behind the face that blocks it. The pocket's core is its rectangle inset by
// FaceTemplateOptions::pocket_inset_mm; a point at least FaceTemplateOptions::void_depth_mm
// behind the face is seen through it.
struct PocketProbeOptions {
  // Every detection, before it is a face: each pocket must show its void. Of its core's samples
  // (every void_sample_px pixels), those with evidence: a depth-stage point seen through the face
  // or on it, or for the others a window whose ZNCC through the face plane is below
  // void_max_zncc (off the plane) or at least FaceTemplateOptions::photo_min_zncc and better by
  // void_uniqueness than void_uniqueness_px either side (on it), textured at void_min_signal_ratio
  // times the noise's variance. A pocket is open with evidence for at least min_void_evidence_share
  // of its samples of which at least min_void_share lies off the plane, closed with more than
  // FaceTemplateOptions::max_pocket_fill of its samples on the plane (blocked; both closed: no
  // pallet); otherwise the frame cannot tell whether it is open (a closed, flush face whose boards
  // the depth stage did not measure looks the same), unless its core's mean grey level is at most
  // max_void_brightness of the solid parts' (the pocket's inside in the pallet's shadow; on the
  // appearance bench real pockets showed 10-35%, faces with flush closed pockets 70-120%). A pocket
  // is open as well where, over its core, the left image and the right one at the face plane's
  // disparity differ by at least void_min_residual_ratio times as much (squared, against what their
  // noise gives) as over the solid parts, and by at least min_unrelated_share of what unrelated
  // pixels (12 px along the row) differ by: what lies behind the face shifts against it, the face's
  // own surface does not (on faint faces of the appearance bench, real pockets 13-210 times the
  // noise's, the solid parts and flush closed pockets 0.7-1.6 times), the disparity searched within
  // residual_tolerance_px of the plane's. The detection from edges asks the converse of the
  // face's solid parts: none may differ so, against the parts' median (a face of the
  // other side, whose pockets' inner edges are where this side's are, puts this side's outer
  // blocks in front of its pockets: 11-1700 times, about all of the unrelated; a strongly
  // textured block a fraction of a pixel off in depth differs by a small share of it).
  int void_sample_px = 4;
  double min_void_evidence_share = 0.05;
  double min_void_share = 0.3;
  double void_min_signal_ratio = 4.0;
  double void_max_zncc = 0.5;
  double void_uniqueness_px = 3.0;
  double void_uniqueness = 0.1;
  double max_void_brightness = 0.5;
  double void_min_residual_ratio = 4.0;
  double residual_tolerance_px = 1.0;
  double min_unrelated_share = 0.5;
  // Blocked pocket probe: a textured surface less than blocked_depth_mm behind the face, at one
  // depth across at least min_blocked_share of the pocket's core (ZNCC of probe_block_px blocks
  // of at least probe_min_zncc at a disparity of that depth range). The long side's own middle
  // bottom board stands 327.5 mm behind the face inside its pockets: keep below that, with the
  // probe's disparity steps (probe_cell_mm) as margin.
  double blocked_depth_mm = 250.0;
  double min_blocked_share = 0.25;
  // The probe works on pixels of about probe_cell_mm on the face (half resolution at HD720).
  double probe_cell_mm = 2.7;
  int probe_block_px = 7;
  double probe_min_zncc = 0.8;
  // ... and better by this than at any depth more than one step away (a repetitive texture
  // matches at several).
  double probe_uniqueness = 0.1;

  void Check() const;  // throws std::invalid_argument
};

namespace locate {

// Whether `r` shows a surface off the plane: at least void_min_residual_ratio times the
// reference's ratio (at least 1) and at least min_unrelated_share of what unrelated pixels give
// (PocketProbeOptions).
bool OffPlane(const PocketProbeOptions& o, const PlaneResidual& r, double reference_ratio);

// What a pocket's core (inset by face_template.pocket_inset_mm) shows, sampled every
// void_sample_px pixels: depth-stage points seen through the face (at least
// face_template.void_depth_mm behind it) or on it (within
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
PocketVoid ExaminePocket(const PocketProbeOptions& options,
                         const FaceTemplateOptions& face_template, double on_plane_mm,
                         const Camera& camera, const OrganizedCloud& cloud,
                         const PhotoEvidence* photo, const VoidTest& test, const Pose& pose,
                         const FaceRect& pocket);

// The share of the pocket's core (its rectangle on the face inset by
// face_template.pocket_inset_mm) that shows a textured surface between
// face_template.void_depth_mm and options.blocked_depth_mm behind the face.
double BlockedPocketShare(const PocketProbeOptions& options,
                          const FaceTemplateOptions& face_template, const Camera& camera,
                          const cv::Mat& left, const cv::Mat& right, cv::Range rows,
                          const Pose& camera_from_pallet, const FaceRect& pocket);

}  // namespace locate
}  // namespace pallet
