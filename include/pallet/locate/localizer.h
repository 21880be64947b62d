#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/camera_hint.h"
#include "pallet/core/pose.h"
#include "pallet/core/status.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/locate/edge_alignment.h"
#include "pallet/locate/face_plane.h"
#include "pallet/locate/face_template.h"
#include "pallet/locate/fork_adjustment.h"
#include "pallet/locate/pocket_probe.h"
#include "pallet/locate/pose_refiner.h"
#include "pallet/locate/window_check.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/stereo_matcher.h"

namespace pallet {

// A second search over a wider envelope, when the first finds no pallet face (or cannot tell) or
// finds one at the edge of its search range: a pallet farther off its expected position than the
// envelope is then outside_envelope with the pose measured where it is, neither missed nor
// clamped to the window's edge. The wider window costs a second depth stage on such frames only.
struct WideSearchOptions {
  bool enabled = true;
  // The wider envelope's largest offsets from the expected face centre, +/-.
  double lateral_mm = 160.0;
  double vertical_mm = 160.0;
  double depth_mm = 200.0;
  // The wider window's limit (the long side at HD1080 takes the image's whole width).
  int max_window_px = 2500000;
  // A frame without a plane in the window is searched wider only when at least this share of
  // the window check's blocks matched a surface within the wider search's depths (a face beyond
  // the window's depths covers a third or more of it; an empty slot's beam a few percent).
  double min_nearby_share = 0.15;
  void Check() const;
};

struct LocalizerOptions {
  // Where the pallet may be (SPEC §4): sizes the search window, bounds the template's search and
  // the window check's placements, and judges a pose outside_envelope. The pipeline's, given to
  // each stage that needs it.
  EnvelopeOptions envelope;
  StereoOptions stereo;
  FacePlaneOptions plane;
  FaceTemplateOptions face_template;
  PocketProbeOptions pocket_probe;
  PoseRefinementOptions refinement;
  EdgeAlignmentOptions alignment;
  // What a frame without a pallet face must show before it is no_pallet.
  WindowCheckOptions window_check;
  WideSearchOptions wide_search;
  // A pallet whose offset from the expected pose exceeds the envelope by more than this is
  // outside_envelope.
  double envelope_tolerance_mm = 3.0;
  double envelope_tolerance_deg = 0.5;
  // Added in quadrature to an outside_envelope pose's position 1-sigma: the refinement's floors
  // were measured inside the envelope; 60-150 mm beyond it (fault_table, docs/RESULTS.md) the
  // face is seen from another angle (the deck's top from above, the blocks' sides) and errors of
  // up to 0.5 mm were measured.
  double outside_envelope_sigma_floor_mm = 0.2;
  // found needs a score of at least min_found_score and 1-sigma position errors of at most
  // max_sigma_mm; otherwise low_confidence. The score: the square root of the face's score (the
  // template's, or where every pocket edge is present in both images at the refined pose and
  // that is higher, the share of the face's edges present there) times 1.5 times the share of
  // the refinement's edge candidates it observed (at most 1).
  double min_found_score = 0.5;
  // The score's edge term: this times the share of the edge candidates observed, at most 1 (so
  // 2/3 of the edges found count as all of them).
  double score_edge_share_weight = 1.5;
  double max_sigma_mm = 2.0;
  // Exposure: a window that shows no pallet but is underexposed (mean grey level below
  // min_mean_grey on the 8-bit scale) or overexposed (more than max_saturated_share of its
  // pixels saturated) is bad_input, not no_pallet: such a frame cannot tell an empty slot from a
  // pallet whose texture is lost (docs/RESULTS.md, lighting groups). 16-bit input is read on the
  // scale of the smallest 2^n - 1 (n = 10 ... 16) that holds its window.
  double min_mean_grey = 16.0;
  double max_saturated_share = 0.02;
  // A pixel at or above this share of the input's full scale is saturated (a sensor's clipped
  // pixels read a little below it after its own corrections).
  double saturation_share_of_full_scale = 0.995;
  // The mean grey level (8-bit scale) a CameraHint's exposure factor aims the window at.
  double target_mean_grey = 110.0;
  // The camera's pose on the truck (ForkAdjustment's truck frame; `pallet locate
  // --truck-from-camera FILE`): with it every measured pallet carries its fork adjustment.
  std::optional<Pose> truck_from_camera;
  void Check() const;  // throws std::invalid_argument
};

struct PocketEstimate {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();  // camera frame, on the face plane
  double width_m = 0.0;
  double height_m = 0.0;
  // Share of the pocket's core seen on the face plane, and seen as a surface less than
  // blocked_depth_mm behind it.
  double face_fill = 0.0;
  double blocked_share = 0.0;
  bool blocked = false;
};

struct PalletEstimate {
  Pose camera_from_pallet = Pose::Identity();
  Pose coarse_camera_from_pallet = Pose::Identity();  // before the Ceres refinement
  YawPitchRoll angles;
  // From the expected pose (the expected face centre, rotation identity), camera frame.
  Eigen::Vector3d offset_from_expected_m = Eigen::Vector3d::Zero();
  // Covariance of (x, y, z of the pallet origin in the camera frame [m], rotation vector of a
  // small rotation in the pallet frame [rad]: about its x (pitch), y (yaw), z (roll)).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // The part of `covariance` that frames of a still scene share and that averaging frames does
  // not reduce (the sigma floors, the coarse pose's where it is added): PoseFilter's split.
  Eigen::Matrix<double, 6, 6> frame_correlated_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d sigma_position_m = Eigen::Vector3d::Zero();
  double sigma_yaw_deg = 0.0;
  double sigma_pitch_deg = 0.0;
  double sigma_roll_deg = 0.0;
  double score = 0.0;                     // in [0, 1]
  std::array<PocketEstimate, 2> pockets;  // left, right
  // Diagnostics: observations used by the refinement.
  bool refined = false;  // the Ceres refinement's pose (else the template's coarse one)
  int plane_observations = 0;
  int edge_observations = 0;
  double template_score = 0.0;
  // A pallet reported, not measured: the template's pose and a coarse covariance (a second
  // pallet in the window).
  bool coarse_only = false;
  // The forks' motion to the pockets, where LocalizerOptions::truck_from_camera is given.
  std::optional<ForkAdjustment> fork_adjustment;
};

// The fork adjustment to `pallet`'s pocket entry: the point midway between its pockets' centres
// (fork_adjustment.cc).
ForkAdjustment ComputeForkAdjustment(const Pose& truck_from_camera, const PalletEstimate& pallet);

// What a search measured: its window, the depth stage's disparity over it, the refinement's edge
// points.
struct LocalizeDiagnostics {
  SearchWindow window;
  cv::Mat disparity_px;                     // CV_32F over the window, NaN where invalid
  std::vector<cv::Point2f> edge_points_px;  // the refinement's edge points, rectified left image
};

struct LocalizeResult {
  Status status = Status::kBadInput;
  std::string message;
  PalletSide side = PalletSide::kShort;
  Eigen::Vector3d expected_face_center_m = Eigen::Vector3d::Zero();
  // pallets[0] is the pallet at the expected position (empty unless one was measured: found,
  // pocket_blocked, outside_envelope, low_confidence); pallets[1], when there is one, a second
  // face in the window (coarse_only, named in the message).
  std::vector<PalletEstimate> pallets;
  // What the search measured, for pictures, logs and debugging (not what a truck acts on).
  LocalizeDiagnostics diagnostics;
  // The window's exposure (mean_grey, saturated_share over exposure_region_px, empty when no
  // window was read); present, with a factor and the advice, when it is out of range.
  CameraHint camera_hint;
  WindowCheckResult window_check;  // ran when no pallet face was found
  StageTimings timings;
};

// The whole localizer: depth stage, face plane, pockets and coarse pose, Ceres refinement.
// Built once per rig (the rectification maps are computed here); Localize may be called from
// several threads at once.
class Localizer {
 public:
  explicit Localizer(const StereoRig& rig, const LocalizerOptions& options = LocalizerOptions());

  const LocalizerOptions& options() const { return options_; }
  const Rectification& rectification() const { return stereo_.rectification(); }
  const StereoRig& rig() const { return stereo_.rig(); }
  // The whole rectified left image of a frame (StereoMatcher::RectifiedLeft), for DrawOverlay.
  cv::Mat RectifiedLeft(const cv::Mat& left) const { return stereo_.RectifiedLeft(left); }

  // `left` and `right` are the rig's images (raw for a raw rig). Never throws for a bad frame:
  // the status says bad_input and the message why.
  LocalizeResult Localize(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                          const Eigen::Vector3d& expected_face_center_m) const;
  // The same at the side's nominal distance straight ahead.
  LocalizeResult Localize(const cv::Mat& left, const cv::Mat& right, PalletSide side) const;

 private:
  // What a search's template match found, for the wider search.
  struct SearchInfo {
    bool matched = false;
    bool has_plane = false;  // a plane facing the camera within the window's depths
    bool at_edge = false;    // the face was found at the edge of the search range
    double score = 0.0;
    bool other_side = false;  // the plane showed the pallet's other side
    Eigen::Vector3d face_center_m = Eigen::Vector3d::Zero();
  };
  // The first search, and where it finds no face (or one at the edge of its range) the wider
  // one (WideSearchOptions).
  LocalizeResult SearchAndWiden(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                const Eigen::Vector3d& expected) const;
  // One search with the window's options `window` and the envelope `envelope` around
  // `expected`; the pose is judged (offset, the options' envelope) against `judged`.
  // `check_window`: a frame without a face runs the window check and the block evidence (the first
  // search; the wider ones only look for a face that the depth stage measured).
  LocalizeResult Search(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                        const Eigen::Vector3d& expected, const Eigen::Vector3d& judged,
                        const SearchWindowOptions& window, const EnvelopeOptions& envelope,
                        bool check_window, SearchInfo* info) const;

  LocalizerOptions options_;
  StereoMatcher stereo_;
};

}  // namespace pallet
