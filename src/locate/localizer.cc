// The localizer: depth stage, face plane, pockets and coarse pose, Ceres refinement, status.
#include "pallet/locate/localizer.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <opencv2/core/utility.hpp>

#include "../core/require.h"
#include "locate_internal.h"
#include "pallet/core/error.h"
#include "pallet/stereo/point_cloud.h"

namespace pallet {
namespace {

bool Positive(double v) { return std::isfinite(v) && v > 0; }
bool Share(double v) { return std::isfinite(v) && v >= 0 && v <= 1; }

const char* PocketName(int index) { return index == 0 ? "left" : "right"; }

std::string Mm(double metres) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << metres * 1000.0 << " mm";
  return s.str();
}

// A camera hint's largest factor: beyond it the frame is black, not dim, and the camera's own
// exposure range (not one step) is the question.
constexpr double kMaxHintFactor = 16.0;

// How the window is exposed: `problem` says why it is too dark or too bright to tell whether a
// pallet is there ("" when it is exposed well enough), `hint` what the camera should change.
struct ExposureCheck {
  std::string problem;
  CameraHint hint;
  double full_scale = 255.0;  // the input's largest grey level
};

// `window` is in the input's grey units, `depth` the input's depth; `roi` the window's place.
ExposureCheck CheckExposure(const LocalizerOptions& o, const cv::Mat& window, int depth,
                            const cv::Rect& roi) {
  ExposureCheck check;
  if (window.empty()) return check;
  double max_value = 0.0;
  cv::minMaxLoc(window, nullptr, &max_value);
  double full_scale = 255.0;
  if (depth == CV_16U) {
    full_scale = 65535.0;
    for (int bits = 10; bits <= 16; ++bits) {
      if (max_value <= (1 << bits) - 1) {
        full_scale = (1 << bits) - 1;
        break;
      }
    }
  }
  check.full_scale = full_scale;
  const double mean = cv::mean(window)[0] * 255.0 / full_scale;
  const double saturated =
      static_cast<double>(cv::countNonZero(window >= 0.995 * full_scale)) / window.total();
  std::ostringstream why;
  why.setf(std::ios::fixed);
  why.precision(1);
  CameraHint& hint = check.hint;
  hint.mean_grey = mean;
  hint.saturated_share = saturated;
  hint.exposure_region_px = roi;
  if (mean < o.min_mean_grey) {
    why << "the search window is underexposed (mean grey level " << mean << " of 255, at least "
        << o.min_mean_grey << " needed)";
    hint.present = true;
    hint.exposure_factor = std::min(o.target_mean_grey / std::max(mean, 0.5), kMaxHintFactor);
  } else if (saturated > o.max_saturated_share) {
    why << "the search window is overexposed (" << saturated * 100 << "% of its pixels saturated, "
        << "at most " << o.max_saturated_share * 100 << "%)";
    // The saturated pixels' true level is unknown: the factor that takes the mean to the target,
    // and at least a halving, which a camera's auto-exposure loop repeats until it is in range.
    hint.present = true;
    hint.exposure_factor = std::min(o.target_mean_grey / std::max(mean, 1.0), 0.5);
  }
  if (hint.present) {
    std::ostringstream what;
    what.setf(std::ios::fixed);
    what.precision(2);
    what << "set the exposure (time or gain) to " << hint.exposure_factor
         << " times the current one, metering on the search window (" << roi.width << "x"
         << roi.height << " px at " << roi.x << ", " << roi.y << ")";
    hint.advice = what.str();
  }
  check.problem = why.str();
  return check;
}

// The coarse pose's covariance: position to a template cell, depth to half the on-plane band,
// angles to a cell over half the face.
Eigen::Matrix<double, 6, 6> CoarseCovariance(const LocalizerOptions& o, const PalletFace& face) {
  const double cell = o.pockets.cell_mm / 1000.0, depth = o.plane.on_plane_mm / 2000.0;
  const double angle = cell / (face.width_m / 2);
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  covariance.diagonal() << cell * cell, cell * cell, depth * depth, angle * angle, angle * angle,
      angle * angle;
  return covariance;
}

// The 1-sigma, angles and offset that follow from an estimate's pose and covariance.
void DeriveFromPose(const Eigen::Vector3d& expected, PalletEstimate* e) {
  const Eigen::Matrix<double, 6, 1> variances = e->covariance.diagonal();
  e->sigma_position_m = variances.head<3>().cwiseSqrt();
  e->sigma_pitch_deg = std::sqrt(variances(3)) * 180.0 / M_PI;
  e->sigma_yaw_deg = std::sqrt(variances(4)) * 180.0 / M_PI;
  e->sigma_roll_deg = std::sqrt(variances(5)) * 180.0 / M_PI;
  e->angles = YawPitchRollFromRotation(e->camera_from_pallet.linear());
  e->offset_from_expected_m = e->camera_from_pallet.translation() - expected;
}

}  // namespace

void FacePlaneOptions::Check() const {
  Require(sample_step_px >= 1, "face plane: sample_step_px must be at least 1");
  Require(Positive(ransac_distance_mm) && Positive(on_plane_mm),
          "face plane: ransac_distance_mm and on_plane_mm must be positive");
  Require(Positive(max_tilt_deg) && max_tilt_deg < 90,
          "face plane: max_tilt_deg must be in (0, 90)");
  Require(ransac_max_iterations >= 1, "face plane: ransac_max_iterations must be at least 1");
  Require(Share(min_face_share), "face plane: min_face_share must be in [0, 1]");
}

void PocketDetectionOptions::Check() const {
  Require(Positive(cell_mm) && cell_mm <= 50, "pockets: cell_mm must be in (0, 50]");
  Require(Positive(void_depth_mm) && Positive(blocked_depth_mm) && blocked_depth_mm > void_depth_mm,
          "pockets: void_depth_mm and blocked_depth_mm must be positive, blocked the larger");
  Require(std::isfinite(search_beyond_envelope_mm) && search_beyond_envelope_mm >= 0,
          "pockets: search_beyond_envelope_mm must be finite and not negative");
  Require(Share(min_match_score) && Share(min_part_fill) && Share(max_pocket_fill) &&
              Share(min_blocked_share) && Share(min_missing_seen_share),
          "pockets: scores and shares must be in [0, 1]");
  Require(std::isfinite(pocket_inset_mm) && pocket_inset_mm >= 0 && pocket_inset_mm < 40,
          "pockets: pocket_inset_mm must be in [0, 40)");
  Require(Positive(probe_cell_mm) && probe_cell_mm <= 20,
          "pockets: probe_cell_mm must be in (0, 20]");
  Require(probe_block_px >= 3 && probe_block_px <= 31,
          "pockets: probe_block_px must be in [3, 31]");
  Require(std::isfinite(probe_min_zncc) && probe_min_zncc > 0 && probe_min_zncc <= 1,
          "pockets: probe_min_zncc must be in (0, 1]");
  Require(std::isfinite(probe_uniqueness) && probe_uniqueness >= 0 && probe_uniqueness < 2,
          "pockets: probe_uniqueness must be in [0, 2)");
  Require(Share(photo_min_face_share), "pockets: photo_min_face_share must be in [0, 1]");
  Require(void_sample_px >= 1 && Share(min_void_evidence_share) && Share(min_void_share) &&
              Positive(void_min_signal_ratio) && std::isfinite(void_max_zncc) &&
              void_max_zncc <= 1 && Positive(void_uniqueness_px) &&
              std::isfinite(void_uniqueness) && void_uniqueness >= 0,
          "pockets: void_sample_px must be at least 1, the void shares in [0, 1], "
          "void_min_signal_ratio and void_uniqueness_px positive, void_max_zncc at most 1");
  Require(Share(max_void_brightness), "pockets: max_void_brightness must be in [0, 1]");
  Require(std::isfinite(void_min_residual_ratio) && void_min_residual_ratio >= 1 &&
              std::isfinite(residual_tolerance_px) && residual_tolerance_px >= 0 &&
              residual_tolerance_px <= 5,
          "pockets: void_min_residual_ratio must be at least 1, residual_tolerance_px in [0, 5]");
  Require(std::isfinite(min_unrelated_share) && min_unrelated_share >= 0,
          "pockets: min_unrelated_share must not be negative");
  Require(photo_window_px >= 3 && photo_window_px <= 31 && photo_window_px % 2 == 1,
          "pockets: photo_window_px must be odd, in [3, 31]");
  Require(std::isfinite(photo_min_zncc) && photo_min_zncc > 0 && photo_min_zncc <= 1,
          "pockets: photo_min_zncc must be in (0, 1]");
  Require(Positive(photo_max_residual_ratio) && Positive(photo_min_signal_ratio),
          "pockets: photo_max_residual_ratio and photo_min_signal_ratio must be positive");
}

void PoseRefinementOptions::Check() const {
  Require(Positive(plane_cell_mm) && plane_cell_mm <= 100,
          "refinement: plane_cell_mm must be in (0, 100]");
  Require(Positive(edge_spacing_mm) && Positive(edge_search_px) && edge_search_px <= 20,
          "refinement: edge_spacing_mm and edge_search_px must be positive (search at most 20)");
  Require(edge_half_length_px >= 0 && edge_half_length_px <= 20,
          "refinement: edge_half_length_px must be in [0, 20]");
  Require(std::isfinite(edge_corner_px) && edge_corner_px >= 0,
          "refinement: edge_corner_px must not be negative");
  Require(std::isfinite(min_edge_step_grey) && min_edge_step_grey >= 0,
          "refinement: min_edge_step_grey must not be negative");
  Require(std::isfinite(min_edge_step_sigmas) && min_edge_step_sigmas >= 0,
          "refinement: min_edge_step_sigmas must not be negative");
  Require(Positive(plane_loss_sigmas) && Positive(edge_loss_sigmas) && Positive(plane_sigma_px) &&
              Positive(edge_sigma_px),
          "refinement: losses and sigmas must be positive");
  Require(min_plane_cells >= 0 && min_right_edge_points >= 0 && min_edge_points >= 1,
          "refinement: min_plane_cells and min_right_edge_points must not be negative, "
          "min_edge_points at least 1");
  Require(rounds >= 1 && rounds <= 10 && max_iterations >= 1,
          "refinement: rounds must be in [1, 10] and max_iterations at least 1");
  for (double floor : {sigma_floor_lateral_mm, sigma_floor_vertical_mm, sigma_floor_depth_mm,
                       sigma_floor_yaw_deg}) {
    Require(std::isfinite(floor) && floor >= 0, "refinement: sigma floors must not be negative");
  }
  Require(std::isfinite(min_correlation_inflation) && min_correlation_inflation >= 1,
          "refinement: min_correlation_inflation must be at least 1");
  Require(min_group_observations >= 1, "refinement: min_group_observations must be at least 1");
  Require(max_rejected_edge_groups >= 0,
          "refinement: max_rejected_edge_groups must not be negative");
  Require(std::isfinite(edge_group_max_offset_px) && edge_group_max_offset_px >= 0,
          "refinement: edge_group_max_offset_px must be finite and not negative");
  Require(std::isfinite(edge_group_max_sigmas) && edge_group_max_sigmas >= 0,
          "refinement: edge_group_max_sigmas must be finite and not negative");
}

void WideSearchOptions::Check() const {
  Require(Positive(lateral_mm) && lateral_mm <= 1000 && Positive(vertical_mm) &&
              vertical_mm <= 1000 && Positive(depth_mm) && depth_mm <= 1000,
          "wide_search: lateral_mm, vertical_mm and depth_mm must be in (0, 1000]");
  Require(max_window_px >= 1 && max_window_px <= 50000000,
          "wide_search: max_window_px must be in [1, 5e7]");
  Require(Share(min_nearby_share), "wide_search: min_nearby_share must be in [0, 1]");
}

void LocalizerOptions::Check() const {
  stereo.Check();
  plane.Check();
  pockets.Check();
  refinement.Check();
  alignment.Check();
  window_check.Check();
  wide_search.Check();
  Require(std::isfinite(envelope_tolerance_mm) && envelope_tolerance_mm >= 0 &&
              std::isfinite(envelope_tolerance_deg) && envelope_tolerance_deg >= 0,
          "localizer: envelope tolerances must not be negative");
  Require(Share(min_found_score), "localizer: min_found_score must be in [0, 1]");
  Require(std::isfinite(outside_envelope_sigma_floor_mm) && outside_envelope_sigma_floor_mm >= 0,
          "localizer: outside_envelope_sigma_floor_mm must not be negative");
  Require(Positive(max_sigma_mm), "localizer: max_sigma_mm must be positive");
  Require(std::isfinite(min_mean_grey) && min_mean_grey >= 0 && min_mean_grey < 255,
          "localizer: min_mean_grey must be in [0, 255)");
  Require(Share(max_saturated_share), "localizer: max_saturated_share must be in [0, 1]");
  Require(
      std::isfinite(target_mean_grey) && target_mean_grey > min_mean_grey && target_mean_grey < 255,
      "localizer: target_mean_grey must be above min_mean_grey and below 255");
}

Localizer::Localizer(const StereoRig& rig, const LocalizerOptions& options)
    : options_(options), stereo_(rig, options.stereo) {
  options_.Check();
}

LocalizeResult Localizer::Localize(const cv::Mat& left, const cv::Mat& right,
                                   PalletSide side) const {
  return Localize(left, right, side,
                  DefaultExpectedFaceCenter(options_.stereo.window.envelope, side));
}

LocalizeResult Localizer::Localize(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                   const Eigen::Vector3d& expected) const {
  SearchInfo info;
  LocalizeResult first =
      Search(left, right, side, expected, expected, options_.stereo.window, true, &info);
  const WideSearchOptions& w = options_.wide_search;
  const bool cannot_tell = first.status == Status::kLowConfidence && first.window_check.ran;
  // A pose at the edge of the search range (a face found there, clamped to it).
  const bool at_edge = info.at_edge && !first.pallets.empty();
  auto edge_is_no_pose = [&](const std::string& why) {
    // A face at the first search's edge is clamped there: no pose to act on.
    first.status = Status::kLowConfidence;
    first.pallets.clear();
    first.message = "a face at the edge of the search range (" + first.message + ")" + why;
    return first;
  };
  if (!w.enabled) return at_edge ? edge_is_no_pose(", the wider search is off") : first;
  if (!(first.status == Status::kNoPallet || cannot_tell || at_edge)) return first;
  // A pallet turned the other way stands in the slot: no face of this side can be near it.
  if (info.other_side) return first;
  // A frame with nothing near the window (no plane in it, and what was matched outside its
  // depths lies beyond the wider search's too: an empty slot's back wall) has no pallet for the
  // wider search to find; it is spared that second depth stage.
  if (first.status == Status::kNoPallet && !info.has_plane && first.window_check.ran) {
    const double fb = stereo_.rectification().FocalPx() * stereo_.rectification().BaselineM();
    const double reach_m =
        std::max(w.depth_mm, options_.stereo.window.envelope.MaxDepthMm()) / 1000.0 +
        options_.stereo.window.depth_margin_mm / 1000.0;
    int near_window = 0;
    for (const float d : first.window_check.outside_disparities_px) {
      const double z = d > 0 ? fb / d : 1e9;
      near_window += std::abs(z - expected.z()) <= reach_m ? 1 : 0;
    }
    if (near_window < w.min_nearby_share * first.window_check.samples) return first;
  }
  auto with_timings = [&](LocalizeResult* r, const LocalizeResult& pass,
                          const std::string& prefix) {
    for (const auto& stage : pass.timings.stages_ms)
      r->timings.Add(prefix + stage.first, stage.second);
  };

  // The wider search: the same expected centre, a wider envelope for the window and the
  // template; it only looks for a face (no window check, no block evidence).
  SearchWindowOptions wide = options_.stereo.window;
  const EnvelopeOptions& e = options_.stereo.window.envelope;
  wide.envelope.misplacement_lateral_mm = std::max(w.lateral_mm, e.MaxLateralMm());
  wide.envelope.truck_side_shift_mm = 0.0;
  wide.envelope.misplacement_vertical_mm = std::max(w.vertical_mm, e.MaxVerticalMm());
  wide.envelope.misplacement_depth_mm = std::max(w.depth_mm, e.MaxDepthMm());
  wide.envelope.truck_travel_mm = 0.0;
  wide.max_window_px = std::max(wide.max_window_px, w.max_window_px);
  SearchInfo wide_info;
  const LocalizeResult second =
      Search(left, right, side, expected, expected, wide, false, &wide_info);
  with_timings(&first, second, "wide_");
  if (wide_info.matched && !wide_info.at_edge &&
      wide_info.score >= options_.pockets.min_match_score) {
    // Where the wider search saw the face, a search with the options' own window centred there
    // measures it whole (the wider window may cut it); the status judges the pose against the
    // expected position and the options' envelope.
    SearchInfo centred_info;
    LocalizeResult centred = Search(left, right, side, wide_info.face_center_m, expected,
                                    options_.stereo.window, false, &centred_info);
    if (!centred.pallets.empty() && centred.status != Status::kBadInput && !centred_info.at_edge) {
      LocalizeResult r = centred;
      r.timings = first.timings;
      with_timings(&r, centred, "centred_");
      r.message += " (found by the wider search)";
      return r;
    }
  }
  // No face in the wider window either: the first search's verdict on the envelope stands (the
  // wider window's unmeasured parts are beyond the envelope, where no pallet of this slot is).
  if (at_edge) return edge_is_no_pose(", not found by the wider search (" + second.message + ")");
  return first;
}

LocalizeResult Localizer::Search(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                 const Eigen::Vector3d& expected, const Eigen::Vector3d& judged,
                                 const SearchWindowOptions& window_options, bool check_window,
                                 SearchInfo* info) const {
  *info = SearchInfo();
  LocalizeResult result;
  result.side = side;
  result.expected_face_center_m = judged;
  ExposureCheck exposure;
  std::string second_pallet;               // a sentence when a second face was seen
  const StereoResult* measured = nullptr;  // the depth stage's result, once it has one
  bool face_plane_found = false;           // the detection found a plane for the face
  // The frame shows what stands where the face would be (the pallet's other side, a face whose
  // pockets are measured closed): its no_pallet does not rest on what was not measured.
  bool shown_not_there = false;
  const PalletFace& face = StandardEurPallet().Face(side);
  auto finish = [&](Status status, const std::string& message) {
    result.status = status;
    result.message = second_pallet.empty() ? message : message + "; " + second_pallet;
    if (status == Status::kNoPallet && !exposure.problem.empty()) {
      result.status = Status::kBadInput;
      result.message =
          exposure.problem + ": cannot tell whether a pallet is there (" + message + ")";
    } else if (status == Status::kNoPallet && measured != nullptr && check_window &&
               !shown_not_there) {
      // no_pallet says the slot is empty: only when the frame can show that.
      const auto start = SteadyClock::now();
      const locate::Camera camera(stereo_.rectification());
      // What the matcher measured: the plane-completed pixels are inferred from their
      // segments' measurements, no evidence that the face was seen where they are.
      cv::Mat matched = measured->disparity.disparity_px;
      const cv::Mat& completed = measured->disparity.completed;
      if (!completed.empty() && cv::countNonZero(completed) > 0) {
        matched = matched.clone();
        matched.setTo(std::numeric_limits<float>::quiet_NaN(), completed);
      }
      // A plane at the face's depth that the template turned down is something face-like:
      // missing pocket edges elsewhere do not show that the slot is empty.
      WindowCheckOptions check_options = options_.window_check;
      check_options.use_pocket_edges = check_options.use_pocket_edges && !face_plane_found;
      result.window_check = CheckWindow(
          check_options, measured->left_rectified, measured->right_rectified, measured->rows_read,
          255.0 / exposure.full_scale, measured->window, matched, face, window_options.envelope,
          Eigen::Vector2d(camera.f, camera.fy), Eigen::Vector2d(camera.cx, camera.cy), expected);
      result.timings.Add("window_check", MsSince(start));
      if (result.window_check.verdict != Status::kOk) {
        result.status = result.window_check.verdict;
        result.message = result.window_check.reason + " (" + result.message + ")";
      }
    }
    // The window's exposure goes with every frame whose window was read; what the camera should
    // change (present) with every frame whose exposure is out of range.
    result.camera_hint = exposure.hint;
    return result;
  };
  try {
    const StereoResult stereo = stereo_.Run(left, right, side, expected, window_options);
    result.timings = stereo.timings;
    result.window = stereo.window;
    // (A window too dark for the depth stage has its exposure checked too.)
    exposure =
        CheckExposure(options_, stereo.left_rectified_roi, left.depth(), stereo.window.roi_px);
    if (stereo.status != Status::kOk) return finish(Status::kBadInput, stereo.message);
    result.disparity_px = stereo.disparity.disparity_px;
    measured = &stereo;

    const LocalizerOptions& o = options_;
    const locate::Camera camera(stereo_.rectification());
    double solid_area = 0.0;
    for (const FaceRect& r : face.solid_rects) solid_area += r.Width() * r.Height();
    const double px_per_m = camera.f / expected.z();
    const double face_pixels = solid_area * px_per_m * px_per_m;

    // Detection: the face plane and the template on the depth stage's cloud; where that finds no
    // face, again with the blocks the depth stage left invalid but that match confidently within
    // the window's disparities, then with the photo-consistency of the images through the plane
    // (the refinement measures on the depth stage's own pixels). A retry's verdict replaces the
    // earlier one only where it finds a face.
    struct Detection {
      bool has_plane = false;
      locate::Plane plane;
      locate::FaceMatch match;
      std::string why;  // when there is no plane
      // The template's occupancy counted windows that agree through the plane: on a texture
      // along the rows (grain, a board's edge seen inside a pocket) they agree at any disparity,
      // so its pockets' fills are no measure of what closes them.
      bool photo_occupancy = false;
      const OrganizedCloud* cloud = nullptr;  // the cloud the template was matched on
    };
    auto detect = [&](const OrganizedCloud& cloud, const FacePlaneOptions& plane_options,
                      const char* plane_stage, const char* pockets_stage,
                      const locate::PhotoEvidence* photo) {
      Detection d;
      d.cloud = &cloud;
      auto start = SteadyClock::now();
      d.has_plane =
          locate::FitFacePlane(plane_options, cloud, stereo.window, face_pixels, &d.plane, &d.why);
      result.timings.Add(plane_stage, MsSince(start));
      if (!d.has_plane) return d;
      start = SteadyClock::now();
      d.match = locate::MatchFaceTemplate(o.pockets, o.plane, window_options.envelope, face, camera,
                                          cloud, d.plane, expected, photo);
      result.timings.Add(pockets_stage, MsSince(start));
      return d;
    };
    auto is_face = [&](const Detection& d) {
      const locate::FaceMatch& m = d.match;
      return m.matched && m.score >= o.pockets.min_match_score &&
             !(m.pocket_fill[0] > o.pockets.max_pocket_fill &&
               m.pocket_fill[1] > o.pockets.max_pocket_fill) &&
             m.block_fill >= o.pockets.min_part_fill && m.solid_fill >= o.pockets.min_part_fill;
    };
    Detection detection = detect(stereo.cloud, o.plane, "plane", "pockets", nullptr);
    // (The retries run in the first search only: the wider ones look for a face that the depth
    // stage measured, and their windows are large.)
    OrganizedCloud block_cloud;  // the depth stage's cloud with the block evidence, if any
    if (!is_face(detection) && o.window_check.detection_uses_block_matches && check_window) {
      auto start = SteadyClock::now();
      DisparityMap filled = stereo.disparity;
      int rescued = 0;
      filled.disparity_px = BlockMatchedDisparity(
          o.window_check, stereo.left_rectified, stereo.right_rectified, stereo.rows_read,
          255.0 / exposure.full_scale, stereo.window, stereo.disparity.disparity_px, &rescued);
      result.timings.Add("block_evidence", MsSince(start));
      if (rescued > 0) {
        filled.valid = filled.disparity_px == filled.disparity_px;  // not NaN
        block_cloud = MakeOrganizedCloud(filled, stereo_.rectification());
        Detection on_blocks = detect(block_cloud, o.plane, "block_plane", "block_pockets", nullptr);
        if (is_face(on_blocks)) detection = std::move(on_blocks);
      }
    }
    // The images through a plane (PocketDetectionOptions' photo_*), built when first needed.
    std::optional<locate::PhotoEvidence> photo_evidence;
    auto photo = [&]() -> const locate::PhotoEvidence& {
      if (photo_evidence) return *photo_evidence;
      auto start = SteadyClock::now();
      locate::PhotoEvidence& p = photo_evidence.emplace();
      p.left = stereo.left_rectified;
      p.right = stereo.right_rectified;
      p.rows = stereo.rows_read;
      p.scale = 255.0 / exposure.full_scale;
      const cv::Rect noise_roi =
          stereo.window.roi_px & cv::Rect(0, p.rows.start, p.left.cols, p.rows.end - p.rows.start);
      cv::Mat noise_area;
      p.left(noise_roi).convertTo(noise_area, CV_32F, p.scale);
      p.noise = EstimateNoise(noise_area);
      p.window_px = o.pockets.photo_window_px;
      p.min_zncc = o.pockets.photo_min_zncc;
      p.max_residual_ratio = o.pockets.photo_max_residual_ratio;
      p.min_signal_ratio = o.pockets.photo_min_signal_ratio;
      result.timings.Add("photo_noise", MsSince(start));
      return p;
    };
    if (!is_face(detection) && o.pockets.photo_consistency_retry && check_window) {
      // A plane from fewer points than the depth stage's own detection needs (on the block
      // evidence's cloud where there is one): the template's photo-consistency then decides
      // whether it is a face.
      FacePlaneOptions plane_options = o.plane;
      plane_options.min_face_share =
          std::min(o.plane.min_face_share, o.pockets.photo_min_face_share);
      Detection by_photo = detect(block_cloud.points_m.empty() ? stereo.cloud : block_cloud,
                                  plane_options, "photo_plane", "photo_pockets", &photo());
      by_photo.photo_occupancy = true;
      if (is_face(by_photo)) detection = std::move(by_photo);
    }
    if (!is_face(detection) && o.alignment.enabled && o.alignment.detect_from_edges &&
        check_window) {
      // The face's outline and its pockets' voids in the images, whatever the depth stage
      // measured.
      auto start = SteadyClock::now();
      Detection by_edges;
      locate::EdgeAlignment alignment;
      by_edges.match = locate::MatchFaceEdges(o.alignment, o.pockets, window_options.envelope, face,
                                              camera, photo(), expected, &alignment);
      result.timings.Add("edge_detection", MsSince(start));
      if (by_edges.match.matched) {
        const Pose& pose = by_edges.match.camera_from_pallet;
        by_edges.has_plane = true;
        by_edges.cloud = &stereo.cloud;
        by_edges.plane.normal = pose.linear().col(2);
        by_edges.plane.distance_m = by_edges.plane.normal.dot(pose.translation());
        if (is_face(by_edges)) detection = std::move(by_edges);
      }
    }
    const bool has_plane = detection.has_plane;
    const locate::Plane& plane = detection.plane;
    const locate::FaceMatch& match = detection.match;
    const std::string& why = detection.why;
    info->has_plane = has_plane;
    face_plane_found = has_plane;
    if (!has_plane) return finish(Status::kNoPallet, "no pallet face: " + why);
    info->matched = match.matched;
    info->at_edge = match.matched && match.at_search_edge;
    info->score = match.score;
    info->face_center_m = match.camera_from_pallet.translation();
    std::ostringstream message;
    message.precision(2);
    message.setf(std::ios::fixed);
    const char* side_name = ToString(side);
    if (!match.matched) return finish(Status::kNoPallet, "no pallet face: " + match.why);
    // A plane the template turned down may be the pallet's other side, turned towards the truck:
    // a face seen where this side's would be shows that no pallet of this side stands there.
    auto other_side_seen = [&]() {
      if (!o.pockets.recognise_other_side || detection.cloud == nullptr) return false;
      const PalletSide other = side == PalletSide::kShort ? PalletSide::kLong : PalletSide::kShort;
      const auto start = SteadyClock::now();
      Detection turned = detection;
      turned.match = locate::MatchFaceTemplate(
          o.pockets, o.plane, window_options.envelope, StandardEurPallet().Face(other), camera,
          *detection.cloud, plane, expected, detection.photo_occupancy ? &photo() : nullptr);
      result.timings.Add("other_side", MsSince(start));
      if (!is_face(turned) || turned.match.score <= match.score) return false;
      info->other_side = true;
      shown_not_there = true;
      message << "no pallet of the " << side_name << " side: the plane at "
              << Mm(turned.match.camera_from_pallet.translation().z()) << " shows the "
              << ToString(other) << " side of a EUR pallet (template score " << turned.match.score
              << "; the " << side_name << " side's " << match.score << ")";
      return true;
    };
    if (match.score < o.pockets.min_match_score) {
      if (other_side_seen()) return finish(Status::kNoPallet, message.str());
      message << "no pallet: the plane at " << Mm(plane.distance_m / plane.normal.z())
              << " does not look like the " << side_name << " side of a EUR pallet (template score "
              << match.score << ", needs " << o.pockets.min_match_score << ")";
      return finish(Status::kNoPallet, message.str());
    }
    if (match.pocket_fill[0] > o.pockets.max_pocket_fill &&
        match.pocket_fill[1] > o.pockets.max_pocket_fill) {
      message << "no pallet: a face without pockets (" << match.pocket_fill[0] * 100 << "% and "
              << match.pocket_fill[1] * 100 << "% of the pockets lie in the face plane)";
      // (Fills from windows that agree through the plane are no measure of what closes them.)
      shown_not_there = !detection.photo_occupancy;
      return finish(Status::kNoPallet, message.str());
    }
    // A part short of the plane is missing only where it was seen behind it; not measured, it
    // may be hidden (a cable in front) or too faint.
    auto unmeasured = [&](double fill, double behind) {
      return fill < o.pockets.min_part_fill &&
             behind < o.pockets.min_missing_seen_share * (1.0 - fill);
    };
    if (unmeasured(match.block_fill, match.block_behind) ||
        unmeasured(match.solid_fill, match.solid_behind)) {
      const bool block = unmeasured(match.block_fill, match.block_behind);
      const double fill = block ? match.block_fill : match.solid_fill;
      const double behind = block ? match.block_behind : match.solid_behind;
      message << "cannot tell whether a pallet is there: a face at "
              << Mm(match.camera_from_pallet.translation().z()) << " whose "
              << (block ? "weakest block lies" : "boards and blocks lie") << " only " << fill * 100
              << "% on the face plane and " << behind * 100
              << "% behind it, the rest not measured (hidden by something in front, or too faint)";
      return finish(Status::kLowConfidence, message.str());
    }
    if (match.block_fill < o.pockets.min_part_fill || match.solid_fill < o.pockets.min_part_fill) {
      if (other_side_seen()) return finish(Status::kNoPallet, message.str());
      message << "no pallet: the blocks of the " << side_name
              << " side are not where the model has "
              << "them (weakest block " << match.block_fill * 100
              << "% on the face plane, the face " << match.solid_fill * 100 << "%)";
      return finish(Status::kNoPallet, message.str());
    }

    auto start = SteadyClock::now();
    locate::Refinement refined =
        o.refinement.enabled
            ? locate::RefinePose(o.refinement, face, camera, stereo.left_rectified, stereo.cloud,
                                 o.plane.on_plane_mm, o.stereo.disparity.tile_size_px,
                                 match.camera_from_pallet)
            : locate::Refinement();
    result.timings.Add("pose_refine", MsSince(start));
    // The score: how well the face matched the model, and how much of the edges was found.
    // (face_score: the template's, or where it is higher the share of the face's edges present
    // in both images at the refined pose.)
    auto score_of = [&match](const locate::Refinement& r, double face_score = -1.0) {
      const double edge_share = r.edge_candidates > 0
                                    ? static_cast<double>(r.edge_observations) / r.edge_candidates
                                    : 0.0;
      const double face_term = std::max(match.score, face_score);
      return std::clamp(std::sqrt(std::max(0.0, face_term) * std::min(1.0, 1.5 * edge_share)), 0.0,
                        1.0);
    };
    if (o.refinement.enabled && o.alignment.enabled &&
        (!refined.ok || score_of(refined) < o.min_found_score)) {
      // The template's pose may be too coarse for the refinement's edge search.
      start = SteadyClock::now();
      locate::AlignmentRange range;
      range.lateral_m = range.vertical_m = range.depth_m = o.alignment.search_mm / 1000.0;
      locate::EdgeAlignment aligned = locate::AlignFaceEdges(o.alignment, face, camera, photo(),
                                                             match.camera_from_pallet, range);
      // The images through the plane judge the edges only where the aligned pose has all the
      // pockets' edges and most of the face's (not one shifted by a board's height).
      auto trusted = [&](const locate::EdgeAlignment& a) {
        return locate::ShowsFaceEdges(o.alignment, a, o.alignment.max_missing_pocket_side_edges);
      };
      if (!trusted(aligned)) {
        // A strong line beside one long edge (a shadow under the face) can outweigh the
        // others: the template's pose itself, where its edges are all there.
        locate::EdgeAlignment at_start = locate::AlignFaceEdges(
            o.alignment, face, camera, photo(), match.camera_from_pallet, locate::AlignmentRange());
        if (trusted(at_start)) aligned = at_start;
      }
      result.timings.Add("edge_alignment", MsSince(start));
      if (trusted(aligned)) {
        start = SteadyClock::now();
        locate::Refinement again = locate::RefinePose(
            o.refinement, face, camera, stereo.left_rectified, stereo.cloud, o.plane.on_plane_mm,
            o.stereo.disparity.tile_size_px, aligned.camera_from_pallet, &photo());
        result.timings.Add("aligned_refine", MsSince(start));
        if (again.ok && (!refined.ok || score_of(again) > score_of(refined))) {
          refined = std::move(again);
        }
      }
    }

    // Each pocket must show its void: seen through by the depth stage, or through the images.
    std::array<locate::PocketVoid, 2> voids;
    std::array<bool, 2> closed_at_face{false, false};
    {
      start = SteadyClock::now();
      locate::VoidTest test;
      test.min_signal_ratio = o.pockets.void_min_signal_ratio;
      test.max_void_zncc = o.pockets.void_max_zncc;
      test.uniqueness_px = o.pockets.void_uniqueness_px;
      test.uniqueness = o.pockets.void_uniqueness;
      const Pose& pose = refined.ok ? refined.camera_from_pallet : match.camera_from_pallet;
      auto examine = [&](const locate::PhotoEvidence* images) {
        for (int p = 0; p < 2; ++p) {
          voids[p] = locate::ExaminePocket(o.pockets, o.plane.on_plane_mm, camera, stereo.cloud,
                                           images, test, pose, face.pockets[p]);
        }
      };
      // The solid parts' disagreement through the plane: the reference for the pockets'.
      locate::PlaneResidual solid_residual;
      auto open_by_windows = [&](const locate::PocketVoid& v) {
        return v.EvidenceShare() >= o.pockets.min_void_evidence_share &&
               v.VoidShare() >= o.pockets.min_void_share;
      };
      // A pocket is closed at the face only on the template's own terms (more than
      // max_pocket_fill of its core on the face plane).
      auto closed = [&](const locate::PocketVoid& v) {
        return !open_by_windows(v) && v.OnPlaneShare() > o.pockets.max_pocket_fill;
      };
      auto open = [&](const locate::PocketVoid& v) {
        return open_by_windows(v) ||
               (!closed(v) && solid_residual.samples > 0 &&
                locate::OffPlane(o.pockets, v.residual, solid_residual.Ratio()));
      };
      // The depth stage's points first; the images only where they do not show both voids.
      examine(nullptr);
      double solid_grey = 0.0;
      if (!open(voids[0]) || !open(voids[1])) {
        for (const FaceRect& rect : face.solid_rects) {
          solid_residual.Add(locate::ResidualThroughPlane(
              camera, photo(), pose, rect, o.pockets.pocket_inset_mm / 1000.0 / 2,
              o.pockets.void_sample_px, o.pockets.residual_tolerance_px));
        }
        examine(&photo());
        solid_grey =
            locate::MeanGrey(camera, photo(), pose, face.solid_rects,
                             o.pockets.pocket_inset_mm / 1000.0 / 2, o.pockets.void_sample_px);
      }
      result.timings.Add("pocket_voids", MsSince(start));
      // One neither shown open nor closed is open all the same when its inside is dark beside
      // the face (in the pallet's shadow), and otherwise cannot tell.
      auto unknown = [&](const locate::PocketVoid& v) {
        return !open(v) && !closed(v) &&
               !(solid_grey > 0 && v.mean_grey <= o.pockets.max_void_brightness * solid_grey);
      };
      std::ostringstream text;
      text.precision(0);
      text.setf(std::ios::fixed);
      if (closed(voids[0]) && closed(voids[1])) {
        text << "no pallet: a face without pockets (of what was measured inside them, "
             << voids[0].VoidShare() * 100 << "% and " << voids[1].VoidShare() * 100
             << "% lies behind the face; " << voids[0].OnPlaneShare() * 100 << "% and "
             << voids[1].OnPlaneShare() * 100 << "% of them on it)";
        shown_not_there = true;
        return finish(Status::kNoPallet, text.str());
      }
      for (int p = 0; p < 2; ++p) closed_at_face[p] = closed(voids[p]);
      for (int p = 0; p < 2; ++p) {
        if (!unknown(voids[p])) continue;
        text << "cannot tell whether a pallet is there: the " << PocketName(p)
             << " pocket shows no void (evidence for " << voids[p].EvidenceShare() * 100
             << "% of it, at least " << o.pockets.min_void_evidence_share * 100 << "% needed, "
             << voids[p].VoidShare() * 100 << "% of that behind the face, at least "
             << o.pockets.min_void_share * 100 << "% needed; its inside at "
             << voids[p].mean_grey / std::max(1e-9, solid_grey) * 100
             << "% of the face's brightness, at most " << o.pockets.max_void_brightness * 100
             << "% for a shadowed void; the images through the face plane differ there "
             << voids[p].residual.Ratio() / std::max(1.0, solid_residual.Ratio())
             << " times as much as on the face, at least " << o.pockets.void_min_residual_ratio
             << " needed), so a face with closed pockets would look the same";
        return finish(Status::kLowConfidence, text.str());
      }
    }

    PalletEstimate estimate;
    estimate.coarse_camera_from_pallet = match.camera_from_pallet;
    estimate.template_score = match.score;
    const PoseRefinementOptions& ro = o.refinement;
    estimate.refined = refined.ok;
    if (refined.ok) {
      estimate.camera_from_pallet = refined.camera_from_pallet;
      estimate.covariance = refined.covariance * refined.correlation_inflation;
      estimate.plane_observations = refined.plane_observations;
      estimate.edge_observations = refined.edge_observations;
      result.edge_points_px = refined.edge_points_px;
    } else {
      estimate.camera_from_pallet = match.camera_from_pallet;
      estimate.covariance = CoarseCovariance(o, face);
    }
    const double floors[6] = {
        ro.sigma_floor_lateral_mm / 1000.0,    ro.sigma_floor_vertical_mm / 1000.0,
        ro.sigma_floor_depth_mm / 1000.0,      0.0,
        ro.sigma_floor_yaw_deg * M_PI / 180.0, 0.0};
    for (int i = 0; i < 6; ++i) {
      estimate.covariance(i, i) += floors[i] * floors[i];
      estimate.frame_correlated_covariance(i, i) = floors[i] * floors[i];
    }
    DeriveFromPose(judged, &estimate);

    // The pockets: closed at the face, or a surface close behind it.
    start = SteadyClock::now();
    std::vector<std::string> blocked;
    std::array<double, 2> blocked_shares{0.0, 0.0};
    cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& range) {
      for (int p = range.start; p < range.end; ++p) {
        blocked_shares[p] = locate::BlockedPocketShare(
            o.pockets, camera, stereo.left_rectified, stereo.right_rectified, stereo.rows_read,
            estimate.camera_from_pallet, face.pockets[p]);
      }
    });
    for (int p = 0; p < 2; ++p) {
      PocketEstimate& pocket = estimate.pockets[p];
      const FaceRect& rect = face.pockets[p];
      pocket.center_m =
          estimate.camera_from_pallet * Eigen::Vector3d(rect.Center().x(), rect.Center().y(), 0.0);
      pocket.width_m = rect.Width();
      pocket.height_m = rect.Height();
      // (Where the template's occupancy came from the images, what the pocket's core showed of
      // its void: the depth stage's points, and windows that agree uniquely along the row.)
      pocket.face_fill = detection.photo_occupancy ? voids[p].OnPlaneShare() : match.pocket_fill[p];
      pocket.blocked_share = blocked_shares[p];
      pocket.blocked = pocket.face_fill > o.pockets.max_pocket_fill || closed_at_face[p] ||
                       pocket.blocked_share >= o.pockets.min_blocked_share;
      if (pocket.blocked) {
        std::ostringstream text;
        text.precision(0);
        text.setf(std::ios::fixed);
        text << "the " << PocketName(p) << " pocket is blocked (";
        if (pocket.face_fill > o.pockets.max_pocket_fill) {
          text << pocket.face_fill * 100 << "% of it closed at the face";
        } else if (closed_at_face[p]) {
          text << voids[p].OnPlaneShare() * 100 << "% of its inside measured on the face plane";
        } else {
          text << pocket.blocked_share * 100 << "% of it shows a surface within "
               << o.pockets.blocked_depth_mm << " mm behind the face";
        }
        text << ")";
        blocked.push_back(text.str());
      }
    }
    result.timings.Add("pocket_probe", MsSince(start));

    estimate.score = score_of(refined);
    if (estimate.score < o.min_found_score && refined.ok && o.alignment.enabled) {
      // The template's score counts what the depth stage measured of the face; on a faint face
      // the images' own edges at the refined pose stand for it (every pocket edge present in
      // both images, as ShowsPocketEdges counts them, and the share of all the face's edges
      // present).
      start = SteadyClock::now();
      const locate::EdgeAlignment at_pose = locate::AlignFaceEdges(
          o.alignment, face, camera, photo(), refined.camera_from_pallet, locate::AlignmentRange());
      result.timings.Add("edge_evidence", MsSince(start));
      if (locate::ShowsPocketEdges(at_pose, o.alignment.max_missing_pocket_side_edges)) {
        const double edges = static_cast<double>(at_pose.edges_present) / at_pose.edges_seen;
        estimate.score = std::max(estimate.score, score_of(refined, edges));
      }
    }
    result.pallets.push_back(estimate);
    if (match.second_found) {
      // Reported, not fitted: the template's pose with the coarse pose's uncertainty.
      PalletEstimate second;
      second.coarse_only = true;
      second.camera_from_pallet = match.second_camera_from_pallet;
      second.coarse_camera_from_pallet = match.second_camera_from_pallet;
      second.template_score = match.second_score;
      second.score = std::clamp(match.second_score, 0.0, 1.0);
      second.covariance = CoarseCovariance(o, face);
      DeriveFromPose(judged, &second);
      for (int p = 0; p < 2; ++p) {
        const FaceRect& rect = face.pockets[p];
        second.pockets[p].center_m =
            second.camera_from_pallet * Eigen::Vector3d(rect.Center().x(), rect.Center().y(), 0.0);
        second.pockets[p].width_m = rect.Width();
        second.pockets[p].height_m = rect.Height();
      }
      result.pallets.push_back(second);
      const Eigen::Vector3d at = second.camera_from_pallet.translation() * 1000.0;
      std::ostringstream text;
      text.precision(0);
      text.setf(std::ios::fixed);
      text << "a second " << side_name << " side in the window at (" << at.x() << ", " << at.y()
           << ", " << at.z() << ") mm, reported as pallets[1] (coarse pose, not measured)";
      second_pallet = text.str();
    }

    // A pose whose score is below min_found_score is not one to act on as measured (a faint face
    // whose refinement may have taken grain lines for its edges: the appearance suite had one 8 mm
    // off at a 0.3 mm 1-sigma): where it is reported all the same (outside the envelope, a blocked
    // pocket), it carries the coarse pose's uncertainty too.
    if (estimate.score < o.min_found_score && refined.ok) {
      PalletEstimate& reported = result.pallets[0];
      reported.covariance += CoarseCovariance(o, face);
      reported.frame_correlated_covariance += CoarseCovariance(o, face);
      DeriveFromPose(judged, &reported);
    }
    const EnvelopeOptions& e = o.stereo.window.envelope;
    const Eigen::Vector3d off = estimate.offset_from_expected_m * 1000.0;
    const double tol = o.envelope_tolerance_mm;
    std::ostringstream outside;
    outside.precision(1);
    outside.setf(std::ios::fixed);
    if (std::abs(off.x()) > e.MaxLateralMm() + tol) {
      outside << "lateral offset " << off.x() << " mm (envelope +-" << e.MaxLateralMm() << ")";
    } else if (std::abs(off.y()) > e.MaxVerticalMm() + tol) {
      outside << "vertical offset " << off.y() << " mm (envelope +-" << e.MaxVerticalMm() << ")";
    } else if (std::abs(off.z()) > e.MaxDepthMm() + tol) {
      outside << "depth offset " << off.z() << " mm (envelope +-" << e.MaxDepthMm() << ")";
    } else if (std::abs(estimate.angles.yaw_deg) > e.MaxYawDeg() + o.envelope_tolerance_deg) {
      outside << "yaw " << estimate.angles.yaw_deg << " deg (envelope +-" << e.MaxYawDeg() << ")";
    }
    if (!outside.str().empty()) {
      // The sigma floors hold inside the envelope, where they were measured; beyond it the face
      // is seen from elsewhere, with errors of its own.
      PalletEstimate& reported = result.pallets[0];
      const double floor = o.outside_envelope_sigma_floor_mm / 1000.0;
      for (int i = 0; i < 3; ++i) {
        reported.covariance(i, i) += floor * floor;
        reported.frame_correlated_covariance(i, i) += floor * floor;
      }
      DeriveFromPose(judged, &reported);
      return finish(Status::kOutsideEnvelope, "a pallet outside the envelope: " + outside.str());
    }
    if (!blocked.empty()) {
      std::string text = blocked[0];
      if (blocked.size() > 1) text += "; " + blocked[1];
      return finish(Status::kPocketBlocked, text);
    }
    if (!refined.ok && o.refinement.enabled) {
      return finish(Status::kLowConfidence, "coarse pose only: " + refined.why);
    }
    const double sigma_mm = estimate.sigma_position_m.maxCoeff() * 1000.0;
    if (estimate.score < o.min_found_score || sigma_mm > o.max_sigma_mm) {
      message << "a pallet, but the estimate is too uncertain (score " << estimate.score
              << ", 1-sigma " << sigma_mm << " mm)";
      return finish(Status::kLowConfidence, message.str());
    }
    message << "the " << side_name << " side of a EUR pallet at "
            << Mm(estimate.camera_from_pallet.translation().z());
    return finish(Status::kFound, message.str());
  } catch (const InputError& e) {
    // Only what the input caused is bad input; any other exception is a bug, and the caller
    // sees it as one.
    measured = nullptr;
    result.pallets.clear();
    return finish(Status::kBadInput, e.what());
  }
}

}  // namespace pallet
