#pragma once

// The rack's front beam, for a truck that puts a pallet down (issue 18): where the beam's top
// front edge is, from one stereo frame, on the same depth stage as the localizer.
//
// The beam frame: its origin on the top front edge where the edge crosses the camera's
// x = expected_edge_m.x() plane, x along the edge (to the camera's right), z the normal of the
// beam's face into the rack, y = z x x (down). camera_from_beam maps beam points to the camera
// frame (the rectified left camera), metres.
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/camera_hint.h"
#include "pallet/core/envelope.h"
#include "pallet/core/pose.h"
#include "pallet/core/status.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/stereo/search_window.h"
#include "pallet/stereo/stereo_matcher.h"

namespace pallet {

// Where the beam's top front edge is at the side's nominal slot (camera frame, metres): under
// a pallet face at the envelope's nominal distance, beam_setback_mm behind it, at the face's
// underside.
Eigen::Vector3d NominalBeamEdgeM(PalletSide side, const EnvelopeOptions& envelope = {});

struct BeamOptions {
  // Where the top front edge is expected, camera frame: at the nominal slot a pallet's face
  // stands 950 mm ahead with its underside 72 mm below the camera, on a beam whose face is 50 mm
  // behind the pallet's.
  Eigen::Vector3d expected_edge_m{0.0, 0.072, 1.0};
  // How far the edge may be from there, +/- (the rack's and the truck's errors and a margin).
  double search_vertical_mm = 40.0;
  double search_depth_mm = 60.0;
  // The stretch of the beam looked at: this far either side of the expected edge's x.
  double half_width_mm = 450.0;
  // The band of the beam's face below its top edge that the face plane is fitted to; at most the
  // face's height (rack beams are 80 to 160 mm high).
  double face_band_mm = 70.0;
  // The depth stage (its search window is the beam's, not a pallet face's).
  StereoOptions stereo;

  // The beam's outline (its top edge as the image shows it): lines across the window whose
  // slope is at most max_outline_slope_deg, scored by the mean step in grey across them (8-bit,
  // over two rows, three columns averaged); a line is a candidate where that step is at least
  // min_edge_step_grey and at least outline_min_step_share of the strongest line's. The
  // candidates are tried from the bottom: the outline is the first with the beam's face below it
  // and something else above it.
  double max_outline_slope_deg = 2.0;
  double min_edge_step_grey = 3.0;
  double outline_min_step_share = 0.1;
  int max_outline_candidates = 6;
  // Per column, the outline's step is looked for within edge_search_px of the candidate line;
  // a point further than edge_outlier_px from the line fitted to them is left out, and the
  // edge must show in at least min_edge_column_share of the window's columns.
  int edge_search_px = 2;
  double edge_outlier_px = 1.0;
  double min_edge_column_share = 0.3;

  // The face plane (a plane is affine in disparity: d = a u + b v + c) is fitted to the grey
  // levels of the face band below the outline, the right image warped through it onto the left
  // (with a gain and an offset between the cameras), by Gauss-Newton from the depth stage's
  // plane where it measured one (RANSAC over its disparities: within plane_inlier_px, at least
  // min_seed_pixels, plane_ransac_iterations samples from a fixed seed) or else from a sweep of
  // the window's disparities and of yaws up to max_face_tilt_deg. The fit's agreement is the
  // normalised cross-correlation of the horizontal grey-level steps through the plane (what runs
  // along the rows matches at any disparity). The face is there when the band's agreement is at
  // least min_band_zncc and falls to at most peak_share of it with the plane moved by
  // peak_offset_px either way (a unique match, not shading), the rows just below the outline
  // agree at least below_share as well as the band, and the rows just above it (behind the
  // beam) at most above_share as well as those below. The rows below and above are each taken
  // in runs of strip_segment_px columns, their agreement the median over the runs: a 50 mm box
  // on the beam, its face on the beam's plane, made the rows above the edge agree as a whole
  // and the rear beam's top edge passed for the front's, 22 mm high (docs/RESULTS.md).
  double plane_inlier_px = 0.5;
  int plane_ransac_iterations = 100;
  int min_seed_pixels = 200;
  double max_face_tilt_deg = 3.5;
  double min_band_zncc = 0.1;
  double peak_offset_px = 3.0;
  double peak_share = 0.6;
  double below_share = 0.5;
  double above_share = 0.5;
  int outline_strip_px = 8;
  int strip_segment_px = 32;
  // Something nearer than the face lying on the edge (a pallet's bottom board, a load standing on
  // the beam) hides it, and its own lower edge passes for the beam's: low_confidence where the
  // depth stage measured something nearer just above the edge in more than a third of its
  // columns, or where the rows above the edge (outline_strip_px, in runs of strip_segment_px
  // columns, the median over the runs) agree best through a plane parallel to the face and
  // hidden_min_nearer_mm to hidden_max_nearer_mm nearer, at least hidden_min_zncc, with the
  // face's own agreement there at most peak_share of that. hidden_min_zncc: the empty beams of
  // two draws (163 frames) reach at most 0.17 by chance, most bottom boards of pallets standing
  // on the beam 0.2 to 0.9 (docs/RESULTS.md).
  double hidden_min_nearer_mm = 10.0;
  double hidden_min_zncc = 0.2;
  double hidden_max_nearer_mm = 150.0;
  // The fit runs on both images smoothed by a Gaussian of this sigma, without the pixels at or
  // above saturated_grey (8-bit scale; 16-bit input on its window's maximum) and their
  // neighbours in the row, for at most max_align_iterations Gauss-Newton steps.
  double smoothing_sigma_px = 1.0;
  double saturated_grey = 250.0;
  int max_align_iterations = 10;
  // A window in which the beam cannot be told (low_confidence: the depth stage could not work on
  // it, or measured too little for no_rack) gets a camera hint (BeamResult::camera_hint) when
  // its mean grey level (8-bit scale) is below half of target_mean_grey, or more than
  // max_saturated_share of it is at or above saturated_grey: the exposure's factor aims at
  // target_mean_grey.
  double target_mean_grey = 110.0;
  double max_saturated_share = 0.02;
  // The face's pitch (about the camera's x axis; a vertical face seen by a level camera: 0) and
  // its 1-sigma, a prior of the fit: a band of the face a few centimetres high shows its pitch
  // poorly, and the edge's depth is the plane's at the band's top.
  double face_pitch_deg = 0.0;
  double face_pitch_sigma_deg = 1.0;
  // A face whose pitch (as BeamResult::angles gives it) is further than this from
  // face_pitch_deg is not taken for the beam's: low_confidence. (On scenes/suites/rack.yaml the
  // beams found lie within -4.0 and +2.9 deg; a board lying along the slot on the beam, its face
  // over the beam's, gave a "beam" pitched 15.5 deg, and the box put on it tilted over the board:
  // docs/RESULTS.md.)
  double max_face_pitch_offset_deg = 5.0;
  // Without a face, the frame is no_rack only when the depth stage measured at least this share
  // of the window and no plane facing the camera in it (something else is there); otherwise
  // "cannot tell" (a face without texture cannot be measured, and a plane whose outline was not
  // found may be the beam: neither shows that there is no beam).
  double min_measured_share_for_no_rack = 0.3;
  // The beam's depth, front to back (the width of its top). Where the camera looks down on the
  // beam, the outline seen is the top's rear edge: the front edge lies this far nearer.
  double beam_depth_mm = 50.0;
  // How far the beams met may differ from beam_depth_mm (1-sigma): it moves the front edge's
  // height by its height x this / its distance, which the height's 1-sigma includes.
  double beam_depth_sigma_mm = 6.0;
  // Where the top is lit unlike the face, its front edge shows as a line too: a line above the
  // outline by the top's height in the image (from beam_depth_mm) within top_gap_tolerance_px
  // is the rear edge, and the outline found the front edge.
  double top_gap_tolerance_px = 1.5;
  // Where the top is as dark as what lies behind the beam, its front edge is the only line: the
  // face's texture then starts at the outline (its agreement through the face plane reaches half
  // the band's about 1 px above the outline: the blur and the top's nearest part), where below
  // a rear edge it starts the top's height in the image (2-3 px) lower. At most this far below
  // the outline, the outline is the front edge.
  double front_edge_max_face_start_px = 0.0;

  // The 1-sigma: the face plane's residuals pooled over square tiles of tile_px (neighbouring
  // pixels share the lens blur and the warp's interpolation), the edge's over runs of
  // edge_run_px columns.
  int tile_px = 16;
  int edge_run_px = 8;
  // How far the step found may lie from the true edge, the same along the edge (1-sigma): the
  // lens blur, the top's two edges a few pixels apart, the step's kernel.
  double edge_position_sigma_px = 0.5;
  // The face plane's 1-sigma is its linearised covariance's divided by the band's agreement
  // (the ZNCC rho of the left and right images' steps through the plane; with
  // plane_sigma_over_agreement) and multiplied by plane_sigma_scale. The fit takes the right
  // image's steps as exact, where rho says that a share 1 - rho of their power is the sensor's
  // noise: on rendered beams the fit's spread over the noise alone is 1.1-3.1 times its
  // linearised covariance, more where rho is low, and 1 / rho makes the share within 2 sigma
  // even over the agreement's range (docs/RESULTS.md).
  bool plane_sigma_over_agreement = true;
  double plane_sigma_scale = 1.0;
  // Beyond these the frame is low_confidence. (The depth's was 3 mm while the plane's 1-sigma was
  // the linearised one, 1.1-3.1 times too small; 5 mm still puts a pallet's front on the beam
  // within 15 mm at 3 sigma.)
  double max_height_sigma_mm = 2.0;
  double max_depth_sigma_mm = 5.0;
  double max_yaw_sigma_deg = 0.5;

  // The uprights beside the slot, where they are in view (BeamResult::uprights), once the beam
  // is found; each upright's front face is found by the slots punched in it (the beams'
  // connectors hook into them, every 50 to 76 mm up the upright), and its inner edge is the
  // face's corner beside them. In a band above the beam's top edge (upright_above_from_mm to
  // upright_above_to_mm above it, the slot's height) the scan goes from upright_inner_mm to
  // upright_outer_mm either side of the expected edge's x along the beam's face plane, one pixel
  // at a time. A strip of upright_strip_px columns over the band's rows (at least
  // upright_min_rows of them in the image) whose grey levels spread by at least
  // upright_min_contrast_grey (8-bit scale, standard deviation) is matched in the right image
  // over the depths an upright's face can have (upright_face_min_mm to upright_face_max_mm
  // behind the beam's face plane: negative in front of it); it is a column of slots where its
  // best match reaches upright_min_zncc, no disparity from 0.3 m nearer to 3 m further matches
  // it better, and its profile up the band repeats (autocorrelation at least
  // upright_min_periodicity) at a pitch of upright_pitch_min_mm to upright_pitch_max_mm. The
  // first half-strip of such columns (from the slot outwards) gives the face's plane (the median
  // of their disparities, a parabola through each strip's best; their 1-sigma their spread, at
  // least upright_min_disparity_sigma_px). An upright runs on below the beam, a load standing on it
  // does not: the same column must be found in a band below the beam's top edge
  // (upright_below_from_mm to upright_below_to_mm, past the beam's face) within two strips' widths
  // along the beam, its plane within 3 sigma and upright_band_tolerance_mm of the one above. The
  // corner: from there towards the slot, within upright_max_inset_mm, the first line of the face's
  // plane along which the grey level steps by at least upright_min_step_grey (8-bit, over the band)
  // and that shows the step in at least upright_min_run_share of its runs of upright_run_rows rows
  // in both images (a slot's edge shows only beside its slots), the right image's within
  // upright_max_corner_offset_px of the plane's. Its 1-sigma: the fits' standard errors,
  // upright_edge_sigma_px (the blur and the corner's shading, the same in both images) and the
  // plane's depth. An upright whose face has no slots, or whose corner shows no step (its side lit
  // as its face), is not found: never a guess. The free width between the uprights is their
  // distance along the beam. (`pallet rack` and BeamLocator; the volume check, which needs the beam
  // alone, does not look for them.)
  bool find_uprights = true;
  double upright_inner_mm = 300.0;
  double upright_outer_mm = 1500.0;
  double upright_above_from_mm = 40.0;
  double upright_above_to_mm = 250.0;
  double upright_below_from_mm = 200.0;
  double upright_below_to_mm = 400.0;
  double upright_band_tolerance_mm = 5.0;
  double upright_min_disparity_sigma_px = 0.3;
  double upright_face_min_mm = -80.0;
  double upright_face_max_mm = 40.0;
  int upright_strip_px = 9;
  int upright_min_rows = 40;
  double upright_min_contrast_grey = 4.0;
  double upright_min_zncc = 0.8;
  double upright_min_periodicity = 0.5;
  double upright_pitch_min_mm = 40.0;
  double upright_pitch_max_mm = 90.0;
  double upright_max_inset_mm = 35.0;
  double upright_min_step_grey = 2.5;
  double upright_min_run_share = 0.9;
  int upright_run_rows = 4;
  double upright_max_corner_offset_px = 0.75;
  double upright_edge_sigma_px = 0.3;

  void Check() const;  // throws std::invalid_argument
};

// One upright's inner edge (the side facing the slot), in the beam frame.
struct UprightEdge {
  bool found = false;
  // Why it was not found (out of view, no edge, the bands disagree), for the record.
  std::string message;
  // Where the edge is along the beam (the beam frame's x, metres) and its 1-sigma; how far
  // behind the beam's face plane the line seen lies (the upright's front or back corner).
  double x_m = std::numeric_limits<double>::quiet_NaN();
  double x_sigma_mm = std::numeric_limits<double>::quiet_NaN();
  double depth_behind_face_mm = std::numeric_limits<double>::quiet_NaN();
  // The line in the rectified left image: its ends in the band above and in the band below.
  std::vector<cv::Point2f> line_px;
};

struct BeamResult {
  // found, no_rack (a measured band without a beam face), low_confidence (cannot tell: too little
  // measured, the edge hidden or too uncertain), bad_input.
  Status status = Status::kBadInput;
  std::string message;
  Pose camera_from_beam = Pose::Identity();
  // The edge point (the frame's origin) in the camera frame, and the angles of the beam frame.
  Eigen::Vector3d edge_m = Eigen::Vector3d::Zero();
  YawPitchRoll angles;
  // 1-sigma of the edge point's height (camera y) and depth (camera z), and of the yaw and the
  // roll (the edge's slope across the image).
  double height_sigma_mm = 0.0;
  double depth_sigma_mm = 0.0;
  double yaw_sigma_deg = 0.0;
  double roll_sigma_deg = 0.0;
  // What was measured: the face band's share that the depth stage measured on the plane, the
  // band's normalised cross-correlation through the plane, the columns that showed the edge.
  double face_share = 0.0;
  double band_zncc = 0.0;
  int edge_columns = 0;
  int window_columns = 0;
  // The top's front edge was seen (the line above it its rear edge, or the face's texture
  // starting at the outline): beam_depth_mm not used.
  bool front_edge_seen = false;
  // Where the face's texture starts below the outline, px (BeamOptions::
  // front_edge_max_face_start_px; NaN where not looked at or the band agrees too little).
  double face_start_px = std::numeric_limits<double>::quiet_NaN();
  // The depth stage's window and the edge's points in the rectified left image (for pictures).
  SearchWindow window;
  std::vector<cv::Point2f> edge_px;
  // The rectified left image's window (CV_32F, the input's grey units).
  cv::Mat left_rectified_roi;
  // The window's exposure; present, with a factor and the advice, on a low_confidence window
  // that is dim or saturated (BeamOptions::target_mean_grey).
  CameraHint camera_hint;
  // The uprights beside the slot (BeamOptions::find_uprights): [0] the left one (towards the
  // beam frame's -x), [1] the right one; the free width between them and its 1-sigma where both
  // were found (NaN otherwise).
  UprightEdge uprights[2];
  double free_width_m = std::numeric_limits<double>::quiet_NaN();
  double free_width_sigma_mm = std::numeric_limits<double>::quiet_NaN();
  StageTimings timings;
};

// Built once per rig; Locate may be called from several threads at once.
class BeamLocator {
 public:
  explicit BeamLocator(const StereoRig& rig, const BeamOptions& options = BeamOptions());

  const BeamOptions& options() const { return options_; }
  const Rectification& rectification() const { return stereo_.rectification(); }
  // The whole rectified left image of a frame (StereoMatcher::RectifiedLeft), for BeamOverlay.
  cv::Mat RectifiedLeft(const cv::Mat& left) const { return stereo_.RectifiedLeft(left); }

  // `left` and `right` are the rig's images (raw for a raw rig), grey or colour, 8 or 16 bit.
  BeamResult Locate(const cv::Mat& left, const cv::Mat& right) const;
  // The same with the edge expected elsewhere (camera frame, metres).
  BeamResult Locate(const cv::Mat& left, const cv::Mat& right,
                    const Eigen::Vector3d& expected_edge_m) const;

 private:
  // The depth stage's window for an edge expected there.
  SearchWindowOptions Window(const Eigen::Vector3d& expected_edge_m) const;

  BeamOptions options_;
  StereoMatcher stereo_;
};

}  // namespace pallet
