#pragma once

// The localizer's stages, internal to the library: the face plane (the only translation unit
// with PCL), the pockets and the coarse pose, the Ceres refinement.

#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "../stereo/image_noise.h"
#include "pallet/core/pose.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/locate/localizer.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/point_cloud.h"
#include "pallet/stereo/search_window.h"

namespace pallet::locate {

// The sub-sample offset, in [-0.5, 0.5], of a peak at `centre` from its two neighbours
// (the vertex of the parabola through the three values); 0 when they do not make a peak.
inline double ParabolaPeakOffset(double left, double centre, double right) {
  const double denominator = left - 2 * centre + right;
  if (!(denominator < 0)) return 0.0;
  return std::clamp(0.5 * (left - right) / denominator, -0.5, 0.5);
}

// A plane n . p = distance in the camera frame, n a unit vector pointing away from the camera.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double distance_m = 0.0;
  int inliers = 0;
  double SignedDistance(const Eigen::Vector3d& p) const { return normal.dot(p) - distance_m; }
};

// The front face's plane from the organised cloud. Returns false with a sentence when there is
// no plane facing the camera with enough points inside the window's depth range.
bool FitFacePlane(const FacePlaneOptions& options, const OrganizedCloud& cloud,
                  const SearchWindow& window, double expected_face_pixels, Plane* plane,
                  std::string* why);

// Rays of the rectified left camera.
struct Camera {
  double f = 0, fy = 0, cx = 0, cy = 0, fb = 0;  // pixels; fb = f * baseline in px * m
  explicit Camera(const Rectification& r)
      : f(r.FocalPx()),
        fy(r.P1(1, 1)),
        cx(r.CxPx()),
        cy(r.CyPx()),
        fb(r.FocalPx() * r.BaselineM()) {}
  Eigen::Vector3d Ray(double u, double v) const { return {(u - cx) / f, (v - cy) / fy, 1.0}; }
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const {
    return {cx + f * p.x() / p.z(), cy + fy * p.y() / p.z()};
  }
};

// What the template match found: the coarse pose and the checks behind it.
struct FaceMatch {
  bool matched = false;
  std::string why;  // when not matched
  Pose camera_from_pallet = Pose::Identity();
  double score = 0.0;  // normalised correlation with the template
  double solid_fill = 0.0;
  double block_fill = 0.0;  // the weakest block (pillar) part
  std::array<double, 2> pocket_fill{0.0, 0.0};
  // The best placement lies at the edge of the search range (the face may be beyond it).
  bool at_search_edge = false;
  // A second face elsewhere in the window (PocketDetectionOptions::report_second_pallet) that
  // passes the same checks; its pose is the template's.
  bool second_found = false;
  Pose second_camera_from_pallet = Pose::Identity();
  double second_score = 0.0;
};

// The images behind the template's photo-consistency test (PocketDetectionOptions): the
// rectified images (CV_32F, only the rows `rows` filled), the factor that takes their grey levels
// to the 8-bit scale, and the left image's noise on that scale.
// The thresholds are PocketDetectionOptions' photo_* ones.
struct PhotoEvidence {
  cv::Mat left, right;
  cv::Range rows;
  double scale = 1.0;
  NoiseModel noise;
  int window_px = 9;
  double min_zncc = 0.85, max_residual_ratio = 1.5, min_signal_ratio = 1.6;
};

// Whether the left image's window around (u, v), textured in both images, agrees with the right
// image at disparity d; unknown for a flat window or one that reaches beyond the images.
enum class PhotoVerdict { kUnknown, kAgrees, kDisagrees };
PhotoVerdict JudgePhoto(const PhotoEvidence& photo, int u, int v, double d);
// JudgePhoto(...) == kAgrees.
bool PhotoConsistent(const PhotoEvidence& photo, int u, int v, double d);

// Casts the window's pixels onto the plane and matches the face's template. The template's
// centre is searched over the envelope plus options.search_beyond_envelope_mm around the
// expected centre; a second face, anywhere else in the window that does not overlap the first.
// With `photo`, the pixels the cloud has no point for are judged by the images through the plane
// (PocketDetectionOptions::photo_*).
FaceMatch MatchFaceTemplate(const PocketDetectionOptions& options, const FacePlaneOptions& plane_o,
                            const EnvelopeOptions& envelope, const PalletFace& face,
                            const Camera& camera, const OrganizedCloud& cloud, const Plane& plane,
                            const Eigen::Vector3d& expected_center_m,
                            const PhotoEvidence* photo = nullptr);

// The share of the pocket's core (its rectangle on the face inset by options.pocket_inset_mm)
// that shows a textured surface between void_depth_mm and blocked_depth_mm behind the face.
double BlockedPocketShare(const PocketDetectionOptions& options, const Camera& camera,
                          const cv::Mat& left, const cv::Mat& right, cv::Range rows,
                          const Pose& camera_from_pallet, const FaceRect& pocket);

// The edge alignment (EdgeAlignmentOptions): the coarse pose shifted by shift_m (camera frame)
// to where the model's edges are strongest in both images; ok false when too few of the edges'
// samples lie within the rows read. The scores are the summed edge steps before and after.
struct EdgeAlignment {
  bool ok = false;
  Pose camera_from_pallet = Pose::Identity();
  Eigen::Vector3d shift_m = Eigen::Vector3d::Zero();
  bool at_search_edge = false;
  int samples = 0;
  double score_before = 0.0, score_after = 0.0;
};

EdgeAlignment AlignFaceEdges(const EdgeAlignmentOptions& options, const PalletFace& face,
                             const Camera& camera, const cv::Mat& left, const cv::Mat& right,
                             cv::Range rows, const Pose& coarse);

// The Ceres refinement and its covariance.
struct Refinement {
  bool ok = false;
  std::string why;
  Pose camera_from_pallet = Pose::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // (t, rotation)
  int plane_observations = 0;
  int edge_observations = 0;
  int edge_candidates = 0;
  double plane_rms_px = 0.0;
  double edge_rms_px = 0.0;
  std::vector<cv::Point2f> edge_points_px;
};

// With `photo`, an edge point where the depth stage has no disparity is judged by the images
// through the plane: its solid side must agree with the plane, its void side must not.
Refinement RefinePose(const PoseRefinementOptions& options, const PalletFace& face,
                      const Camera& camera, const cv::Mat& left, const OrganizedCloud& cloud,
                      double on_plane_mm, const Pose& coarse, const PhotoEvidence* photo = nullptr);

}  // namespace pallet::locate
