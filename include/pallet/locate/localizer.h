#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/pose.h"
#include "pallet/core/status.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/locate/window_check.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/stereo_matcher.h"

namespace pallet {

// The front face's plane: RANSAC (PCL) over a subsample of the window's points, for planes whose
// normal is within max_tilt_deg of the optical axis (a vertical face turned towards the camera),
// then least-squares refits on the points near it (every other pixel along rows and columns).
struct FacePlaneOptions {
  int sample_step_px = 3;  // every n-th pixel along rows and columns goes into RANSAC
  double ransac_distance_mm = 6.0;
  double max_tilt_deg = 20.0;
  int ransac_max_iterations = 200;
  // A point this near the plane (along the plane's normal) is on the face plane.
  double on_plane_mm = 8.0;
  // Fewer points on the plane than this share of the face's expected area (in pixels) means
  // nothing there is a face.
  double min_face_share = 0.25;
  void Check() const;
};

// The pockets: the window's pixels are cast onto the face plane, and the plane's occupancy (on
// the plane, behind it, unknown) is correlated with the face of the EPAL model, so both pockets,
// the blocks between and beside them and the boards above and below must be where the model has
// them.
struct PocketDetectionOptions {
  double cell_mm = 5.0;
  // A point this far behind the face plane counts as seen through a void.
  double void_depth_mm = 30.0;
  // The template may be found this far beyond the envelope (so a pallet beyond it is reported,
  // not missed), within the window.
  double search_beyond_envelope_mm = 40.0;
  // Normalised correlation with the face's template (1 = every cell as the model has it).
  double min_match_score = 0.45;
  // Each solid part of the face must have at least this share of its cells on the plane...
  double min_part_fill = 0.5;
  // ... and where it does not, the part is missing (no_pallet) only when at least this share of
  // its shortfall was seen behind the plane; a part that was mostly not measured (hidden by
  // something in front of it, or too faint) cannot show that the pallet is not there, and the
  // frame is low_confidence ("cannot tell").
  double min_missing_seen_share = 0.5;
  // A plane the template turned down is matched with the other side's template too: where that
  // is a face (and scores higher), the pallet stands turned, and the frame is no_pallet for
  // this side, whatever the window check could measure around it.
  bool recognise_other_side = true;
  // ... and a pocket at most this share, or the face has no pocket there (a fake face).
  double max_pocket_fill = 0.35;
  // The pocket's core, inset from its edges, is what the fills and the probe look at.
  double pocket_inset_mm = 12.0;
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
  // Look for a second face of the same side elsewhere in the window (a window wider than the
  // envelope's, or pallets closer than a rack's bays): it is reported as pallets[1] with its
  // coarse pose, never fitted. Its template score and fills must pass the same limits.
  bool report_second_pallet = true;
  // Where the depth stage's cloud (and the block evidence) shows no face, the template is matched
  // once more with the photo-consistency of the two images through the face plane for the pixels
  // the depth stage left invalid: a textured pixel whose photo_window_px window agrees with the
  // right image at the plane's disparity (a ZNCC of at least photo_min_zncc, or within the
  // noise: the residual variance at most photo_max_residual_ratio times the pair's noise
  // variance, each window's variance at least photo_min_signal_ratio times its noise variance)
  // counts as on the plane; one that disagrees, or a flat one, as before (not on the plane). A
  // faint texture that the depth stage could not match uniquely still says which pixels lie on the
  // plane. The retry's face plane needs this share of the face's pixels (FacePlaneOptions'
  // min_face_share for the depth stage's own detection). The refinement measures on the depth
  // stage's pixels alone (edges whose solid side agreed through the plane only were tried: on
  // faint grain along the board they locked onto the grain, up to 9 mm off in y).
  // Every detection, before it is a face: each pocket must show its void. Of its core's samples
  // (every void_sample_px pixels), those with evidence: a depth-stage point seen through the face
  // or on it, or for the others a window whose ZNCC through the face plane is below
  // void_max_zncc (off the plane) or at least photo_min_zncc and better by void_uniqueness than
  // void_uniqueness_px either side (on it), textured at void_min_signal_ratio times the noise's
  // variance. A pocket is open with evidence for at least min_void_evidence_share of its samples
  // of which at least min_void_share lies off the plane, closed with more than max_pocket_fill of
  // its samples on the plane (blocked; both closed: no pallet); otherwise the frame cannot tell
  // whether it is open (a closed, flush face whose boards the depth stage did not measure looks
  // the same), unless its core's mean grey level is at most max_void_brightness of the solid parts'
  // (the pocket's inside in the pallet's shadow; on the appearance bench real pockets showed
  // 10-35%, faces with flush closed pockets 70-120%). A pocket is open as well where, over its
  // core, the left image and the right one at the face plane's disparity differ by at least
  // void_min_residual_ratio times as much (squared, against what their noise gives) as over the
  // solid parts, and by at least min_unrelated_share of what unrelated pixels (12 px along the
  // row) differ by: what lies behind the face shifts against it, the face's own surface does not
  // (on faint faces of the appearance bench, real pockets 13-210 times the noise's, the solid
  // parts and flush closed pockets 0.7-1.6 times), the disparity searched within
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
  bool photo_consistency_retry = true;
  double photo_min_face_share = 0.08;
  int photo_window_px = 9;
  double photo_min_zncc = 0.85;
  double photo_max_residual_ratio = 1.5;
  double photo_min_signal_ratio = 1.6;
  void Check() const;
};

// Ceres refinement of the full camera_from_pallet: the face's disparities, averaged in cells,
// against the plane's predicted disparity, and sub-pixel intensity edges along the model's
// solid/void boundaries against their projection, with robust losses; the covariance of the
// solution (ceres::Covariance) gives the reported 1-sigma.
struct PoseRefinementOptions {
  bool enabled = true;
  // Face cells of about this size on the face (so the long side at HD1080 has as many as the
  // short side at HD720).
  double plane_cell_mm = 16.0;
  // Edge points: one every edge_spacing_mm along each model edge, searched up to
  // edge_search_px across it (2 px from the second round on) on a profile averaged over
  // 2 * edge_half_length_px + 1 pixels along it; none nearer a corner than edge_corner_px.
  double edge_spacing_mm = 7.0;
  double edge_search_px = 4.0;
  int edge_half_length_px = 3;
  double edge_corner_px = 4.0;
  // The edge's step (the difference of the profile's averages on its two sides, 8-bit grey
  // levels) must be at least this.
  double min_edge_step_grey = 3.0;
  // From the edge-aligned pose (EdgeAlignmentOptions), where the images' noise is known: a step
  // of this many sigmas of the profile's noise is enough (a dim frame's edges).
  double min_edge_step_sigmas = 4.0;
  // Robust losses (Huber) in units of the residual's sigma.
  double plane_loss_sigmas = 3.0;
  double edge_loss_sigmas = 3.0;
  // Noise of one observation before the a-posteriori scaling: a cell's mean disparity, an edge
  // point's position.
  double plane_sigma_px = 0.05;
  double edge_sigma_px = 0.2;
  // Fewer face cells than min_plane_cells (or, from the edge-aligned pose, fewer right-image
  // edge points than min_right_edge_points) leave the depth unmeasured, and fewer than
  // min_edge_points on the vertical or on the horizontal edges x or y: the pose stays coarse.
  int min_plane_cells = 10;
  int min_right_edge_points = 8;
  int min_edge_points = 4;
  int rounds = 2;  // edge search and solve, repeated from the refined pose
  int max_iterations = 15;
  // Errors that do not average out over the observations (the disparity's residual bias, the
  // edge profiles that the pockets' inner surfaces shape): added in quadrature to the
  // covariance's 1-sigma. Set from the spread of the errors over locate_accuracy_table's sweep
  // (docs/RESULTS.md), so that about 95% of errors fall within 2 sigma; the vertical one again
  // on the band-limited renderer's frames (0.07 mm before: 99.5% / 100% of the sweep's vertical
  // errors within 2 sigma there).
  double sigma_floor_lateral_mm = 0.04;
  double sigma_floor_vertical_mm = 0.05;
  double sigma_floor_depth_mm = 0.04;
  double sigma_floor_yaw_deg = 0.003;
  // Observations within a tile of the stereo stage share its plane, so their errors are
  // correlated: the covariance is multiplied by the face cells per tile, (tile / cell)^2 in
  // pixels with the depth stage's DisparityOptions::tile_size_px (about 7 on the short side at
  // HD720, 3.5 on the long side at HD1080), and at least min_correlation_inflation. (A constant 4,
  // the long side's, left the short side's depth and yaw 1-sigma a third too small on the
  // appearance suite: 82-88% of depth errors within 2 sigma.)
  double min_correlation_inflation = 1.0;
  // The observations' errors share biases within a part of the face (its texture, its grain's
  // direction) and along a model edge (what lies beside it): where the mean residuals of the
  // parts (face cells) or of the edges (edge points, per image) scatter more than their noise
  // allows, the covariance is computed with that kind's weight divided by the ratio (their
  // chi-square per degree of freedom, groups of at least min_group_observations; at least 1).
  bool group_scatter_inflation = true;
  int min_group_observations = 3;
  // A model edge's points in one image whose mean residual is more than edge_group_max_offset_px
  // and edge_group_max_sigmas of its noise (the edge points' spread, with the correlation's
  // inflation)
  // lie on another line than the edge: up to max_rejected_edge_groups such groups are set aside,
  // the worst first, and the pose solved again (while the rest still fixes it).
  int max_rejected_edge_groups = 3;
  double edge_group_max_offset_px = 0.5;
  double edge_group_max_sigmas = 4.0;
  void Check() const;
};

// The edge alignment, between the template and the refinement when the refinement from the
// template's pose fails or scores below LocalizerOptions::min_found_score: the template's pose
// (5 mm cells, on a face the depth stage measured only in part) can be off by more than the
// refinement's edge search. The pose is shifted by up to +-search_mm along each camera axis to
// where the model's solid/void boundaries, sampled every spacing_mm, add up to the strongest
// steps in the left and right images (each stretch of polarity_segment_mm with its own sign in
// each image; profiles across each edge in step_px steps, averaged over 2 * half_length_px + 1
// pixels along it; depth in depth_step_mm steps), and the refinement runs again from there
// (from the template's pose itself where the shifted one lacks a pocket edge and the template's
// has them all: a strong shadow line beside one long edge can outweigh the others). Its result
// is kept when it scores better.
//
// The same search is the last detection attempt (detect_from_edges) where the depth stage's
// cloud, the block evidence and the photo-consistency retry found no face: over the template's
// whole search range and the envelope's yaw (first in steps coarse_factor times larger on
// smoothed profiles, the yaw in coarse_yaw_step_deg steps, then in yaw_step_deg steps: a yaw of
// 0.5 deg moves the long side's ends by about 2.4 px in the image, so the yaw's fine step is
// about the lateral one's at the ends). A face needs every pocket edge and min_edge_share of all
// the face's edges present (a mean step of min_edge_sigmas of its noise above what the noise
// alone gives), and its solid
// parts on the plane: at most max_solid_disagree_share of their textured windows (every
// photo_sample_px pixels; textured at photo_min_signal_ratio times the noise's variance, more
// than the template's photo test needs: a faint window agrees within the noise with any plane)
// off it, where at least min_textured_windows are textured (a handful on a faint face, a glint
// or a stamp, says nothing of the face's plane). Its pockets' voids are then examined as for every
// detection (PocketDetectionOptions::min_void_share).
struct EdgeAlignmentOptions {
  bool enabled = true;
  double search_mm = 20.0;
  double spacing_mm = 5.0;
  double step_px = 0.5;
  int half_length_px = 3;
  double depth_step_mm = 1.0;
  bool detect_from_edges = true;
  double yaw_step_deg = 0.1;
  double coarse_yaw_step_deg = 0.5;
  double coarse_factor = 4.0;
  double min_edge_sigmas = 4.0;
  // Each stretch of this length along an edge has a polarity of its own (which side is darker)
  // in each image: what a pocket shows behind the face changes along its edge (the pallet's
  // shadow, a lit wall beyond) and between the two images (parallax), and so does what lies
  // beyond the outline.
  double polarity_segment_mm = 25.0;
  double min_edge_share = 0.6;
  // Where the depth stage found the face (the alignment before the refinement, and the edges
  // that stand for a faint face's score), up to this many of the pockets' side edges may lack
  // their step: seen obliquely, a block's own side face beside its front can be lit as brightly
  // (another renderer's long side). A pose shifted by a board's height or a block's width misses
  // top or bottom edges or more side edges. The detection from edges alone needs them all.
  int max_missing_pocket_side_edges = 1;
  double max_solid_disagree_share = 0.5;
  int min_textured_windows = 20;
  int photo_sample_px = 4;
  double photo_min_signal_ratio = 4.0;
  void Check() const;  // throws std::invalid_argument
};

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
  StereoOptions stereo;
  FacePlaneOptions plane;
  PocketDetectionOptions pockets;
  PoseRefinementOptions refinement;
  EdgeAlignmentOptions alignment;
  // What a frame without a pallet face must show before it is no_pallet.
  WindowCheckOptions window_check;
  WideSearchOptions wide_search;
  // A pallet whose offset from the expected pose exceeds the envelope (StereoOptions' window
  // envelope) by more than this is outside_envelope.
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
  double max_sigma_mm = 2.0;
  // Exposure: a window that shows no pallet but is underexposed (mean grey level below
  // min_mean_grey on the 8-bit scale) or overexposed (more than max_saturated_share of its
  // pixels saturated) is bad_input, not no_pallet: such a frame cannot tell an empty slot from a
  // pallet whose texture is lost (docs/RESULTS.md, lighting groups). 16-bit input is read on the
  // scale of the smallest 2^n - 1 (n = 10 ... 16) that holds its window.
  double min_mean_grey = 16.0;
  double max_saturated_share = 0.02;
  // The mean grey level (8-bit scale) a CameraHint's exposure factor aims the window at.
  double target_mean_grey = 110.0;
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
};

// What the camera should change when the search window is too dark or too bright to decide:
// the factor on the exposure (time or gain) that brings the window's mean grey level to
// LocalizerOptions::target_mean_grey (for an overexposed window at most 0.5: the saturated
// pixels' level is unknown, so a camera's exposure loop repeats it), and the window as the
// auto-exposure (metering) region, in pixels of the rectified left image.
struct CameraHint {
  bool present = false;
  double exposure_factor = 1.0;
  cv::Rect exposure_region_px;
  double mean_grey = 0.0;        // the window's, on the 8-bit scale
  double saturated_share = 0.0;  // of the window's pixels
  std::string advice;            // a sentence for the log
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
  SearchWindow window;
  cv::Mat disparity_px;                     // CV_32F over the window, NaN where invalid
  std::vector<cv::Point2f> edge_points_px;  // the refinement's edge points, rectified left image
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
  // One search with the window's options `window` around `expected`; the pose is judged (offset,
  // envelope) against `judged`. `check_window`: a frame without a face runs the window check
  // and the block evidence (the first search; the wider ones only look for a face that the
  // depth stage measured).
  LocalizeResult Search(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                        const Eigen::Vector3d& expected, const Eigen::Vector3d& judged,
                        const SearchWindowOptions& window, bool check_window,
                        SearchInfo* info) const;

  LocalizerOptions options_;
  StereoMatcher stereo_;
};

}  // namespace pallet
