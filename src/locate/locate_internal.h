#pragma once

// The localizer's stages, internal to the library: the face plane (the only translation unit
// with PCL), the pockets and the coarse pose, the Ceres refinement.

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "../core/rectified_camera.h"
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

// A CV_32F image at (x, y), bilinear; the caller keeps (x, y) and (x + 1, y + 1) inside it.
inline float BilinearAt(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const float* r0 = image.ptr<float>(y0);
  const float* r1 = image.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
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
using Camera = RectifiedCamera;

// What the template match found: the coarse pose and the checks behind it.
struct FaceMatch {
  bool matched = false;
  std::string why;  // when not matched
  Pose camera_from_pallet = Pose::Identity();
  double score = 0.0;  // normalised correlation with the template
  double solid_fill = 0.0;
  double block_fill = 0.0;  // the weakest block (pillar) part
  // Seen behind the plane: on that block, and over the solid parts (the rest of what is not on
  // the plane was not measured).
  double block_behind = 0.0, solid_behind = 0.0;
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
// image at disparity d; unknown for a flat window (variance below min_signal_ratio times the
// noise's, PhotoEvidence's own for 0) or one that reaches beyond the images.
enum class PhotoVerdict { kUnknown, kAgrees, kDisagrees };
PhotoVerdict JudgePhoto(const PhotoEvidence& photo, int u, int v, double d,
                        double min_signal_ratio = 0.0);
// The stricter test of a pocket's void: a window textured at min_signal_ratio times the noise
// disagrees when its ZNCC at d is below max_void_zncc, and agrees only when its ZNCC there is at
// least PhotoEvidence::min_zncc and better by `uniqueness` than at d +- uniqueness_px (a texture
// that matches all along the row, such as grain along a board, says nothing).
struct VoidTest {
  double min_signal_ratio = 4.0;
  double max_void_zncc = 0.5;
  double uniqueness_px = 3.0;
  double uniqueness = 0.1;
};
PhotoVerdict JudgeVoid(const PhotoEvidence& photo, int u, int v, double d, const VoidTest& test);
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

// The images' disagreement through the face plane of `pose` over a rectangle (inset by
// inset_m), sampled every `step` pixels: the squared difference of the left image and the right
// one at the plane's disparity (or within tolerance_px of it in 0.5 px steps, where that is
// smallest: a pose a little off in depth), added up, and what the images' noise alone would give
// (both on the 8-bit scale). Their ratio is about 1 where the rectangle lies on the plane or is
// flat, and above it where a textured surface or an occluding edge lies off it.
// The same against unrelated pixels of the right image (12 px along the row either way): what
// the texture gives where the images do not correspond. A part lies off the plane when its
// ratio is high and its excess over the noise is a good share of the unrelated one's (a
// textured part a fraction of a pixel off in disparity differs too, but much less than that).
struct PlaneResidual {
  double squared = 0.0, expected = 0.0;
  double unrelated_squared = 0.0, unrelated_expected = 0.0;
  int samples = 0;
  double Ratio() const { return expected > 0 ? squared / expected : 0.0; }
  // (squared - expected) over (unrelated_squared - unrelated_expected), per sample.
  double ShareOfUnrelated() const {
    const double unrelated = (unrelated_squared - unrelated_expected) / 2;
    return unrelated > 0 ? (squared - expected) / unrelated : 1.0;
  }
  void Add(const PlaneResidual& o) {
    squared += o.squared;
    expected += o.expected;
    unrelated_squared += o.unrelated_squared;
    unrelated_expected += o.unrelated_expected;
    samples += o.samples;
  }
};
PlaneResidual ResidualThroughPlane(const Camera& camera, const PhotoEvidence& photo,
                                   const Pose& pose, const FaceRect& rect, double inset_m, int step,
                                   double tolerance_px);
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

// The mean grey level (8-bit scale) of the left image over the rectangles (inset by inset_m)
// of the face of `pose`, sampled every `step` pixels.
double MeanGrey(const Camera& camera, const PhotoEvidence& photo, const Pose& pose,
                const std::vector<FaceRect>& rects, double inset_m, int step);

// The share of the pocket's core (its rectangle on the face inset by options.pocket_inset_mm)
// that shows a textured surface between void_depth_mm and blocked_depth_mm behind the face.
double BlockedPocketShare(const PocketDetectionOptions& options, const Camera& camera,
                          const cv::Mat& left, const cv::Mat& right, cv::Range rows,
                          const Pose& camera_from_pallet, const FaceRect& pocket);

// The edge alignment (EdgeAlignmentOptions): the pose `start` shifted by shift_m (camera frame)
// and turned by yaw_rad about the pallet's vertical to where the model's edges are strongest in
// both images, searched over `range` (+-, from `start`; a yaw range of 0 keeps the yaw and
// searches in the fine steps alone). ok is false when too few of the edges' samples lie within
// the rows read. An edge is present when its mean step in each image (each stretch of
// polarity_segment_mm with its own polarity in each image) is at least min_edge_sigmas of the
// noise of that mean above what the noise alone gives.
struct AlignmentRange {
  double lateral_m = 0.0, vertical_m = 0.0, depth_m = 0.0, yaw_rad = 0.0;
};
struct EdgeAlignment {
  bool ok = false;
  Pose camera_from_pallet = Pose::Identity();
  Eigen::Vector3d shift_m = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  bool at_search_edge = false;
  int samples = 0;
  int edges_seen = 0, edges_present = 0;
  int pocket_edges_seen = 0, pocket_edges_present = 0;
  int pocket_side_edges_missing = 0;  // of the pocket edges not present, those vertical on the face
};

// Whether an alignment shows the pockets: every pocket edge present, but for up to
// max_missing_side_edges of their side edges; and the face: also min_edge_share of all its edges.
bool ShowsPocketEdges(const EdgeAlignment& alignment, int max_missing_side_edges);
bool ShowsFaceEdges(const EdgeAlignmentOptions& options, const EdgeAlignment& alignment,
                    int max_missing_side_edges);

EdgeAlignment AlignFaceEdges(const EdgeAlignmentOptions& options, const PalletFace& face,
                             const Camera& camera, const PhotoEvidence& images, const Pose& start,
                             const AlignmentRange& range);

// The detection from the face's edges, for a face the depth stage did not measure: the alignment
// over the whole search range of the template (the envelope plus search_beyond_envelope_mm, the
// pallet's yaw) from the expected face centre, facing the camera; a face when every pocket edge
// and min_edge_share of all edges are present, each pocket shows a void through the images
// (min_void_share of its textured windows off the face plane, at most max_pocket_agree_share on
// it), and the solid parts do not lie off it (at most max_solid_disagree_share). The FaceMatch's
// score is the share of edges present, its fills the images' agreement with the plane.
FaceMatch MatchFaceEdges(const EdgeAlignmentOptions& options, const PocketDetectionOptions& pockets,
                         const EnvelopeOptions& envelope, const PalletFace& face,
                         const Camera& camera, const PhotoEvidence& images,
                         const Eigen::Vector3d& expected_center_m, EdgeAlignment* alignment);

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
  double correlation_inflation = 1.0;  // the face cells per tile of the depth stage
  std::vector<cv::Point2f> edge_points_px;
};

// With `photo`, an edge point where the depth stage has no disparity is judged by the images
// through the plane: its solid side must agree with the plane, its void side must not.
// `tile_px` is the depth stage's tile (DisparityOptions::tile_size_px).
Refinement RefinePose(const PoseRefinementOptions& options, const PalletFace& face,
                      const Camera& camera, const cv::Mat& left, const OrganizedCloud& cloud,
                      double on_plane_mm, int tile_px, const Pose& coarse,
                      const PhotoEvidence* photo = nullptr);

}  // namespace pallet::locate
