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
#include "../core/steady_clock.h"
#include "pallet/core/error.h"
#include "pallet/stereo/point_cloud.h"
#include "search_steps.h"

namespace pallet {
namespace {

bool Positive(double v) { return std::isfinite(v) && v > 0; }
bool Share(double v) { return std::isfinite(v) && v >= 0 && v <= 1; }

// no_pallet says the slot is empty: only when the frame can show that. The window check on
// what the matcher measured (`measured`, the input's grey levels up to `full_scale`) may turn
// the result into "cannot tell".
void CheckSlotIsEmpty(const LocalizerOptions& o, const Rectification& rectification,
                      const StereoResult& measured, double full_scale, const PalletFace& face,
                      const EnvelopeOptions& envelope, const Eigen::Vector3d& expected,
                      bool face_plane_found, LocalizeResult* result) {
  const auto start = SteadyClock::now();
  const locate::Camera camera(rectification);
  // What the matcher measured: the plane-completed pixels are inferred from their segments'
  // measurements, no evidence that the face was seen where they are.
  cv::Mat matched = measured.disparity.disparity_px;
  const cv::Mat& completed = measured.disparity.completed;
  if (!completed.empty() && cv::countNonZero(completed) > 0) {
    matched = matched.clone();
    matched.setTo(std::numeric_limits<float>::quiet_NaN(), completed);
  }
  // A plane at the face's depth that the template turned down is something face-like: missing
  // pocket edges elsewhere do not show that the slot is empty.
  WindowCheckOptions check_options = o.window_check;
  check_options.use_pocket_edges = check_options.use_pocket_edges && !face_plane_found;
  result->window_check = CheckWindow(
      check_options, measured.left_rectified, measured.right_rectified, measured.rows_read,
      255.0 / full_scale, measured.window, matched, face, envelope,
      Eigen::Vector2d(camera.f, camera.fy), Eigen::Vector2d(camera.cx, camera.cy), expected);
  result->timings.Add("window_check", MsSince(start));
  if (result->window_check.verdict) {
    result->status = *result->window_check.verdict;
    result->message = result->window_check.reason + " (" + result->message + ")";
  }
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
  Require(std::isfinite(depth_tolerance_mm) && depth_tolerance_mm >= 0,
          "face plane: depth_tolerance_mm must be finite and not negative");
}

void FaceTemplateOptions::Check() const {
  Require(Positive(cell_mm) && cell_mm <= 50, "face_template: cell_mm must be in (0, 50]");
  Require(Positive(void_depth_mm), "face_template: void_depth_mm must be positive");
  Require(std::isfinite(search_beyond_envelope_mm) && search_beyond_envelope_mm >= 0,
          "face_template: search_beyond_envelope_mm must be finite and not negative");
  Require(Positive(second_pallet_reach_mm) && second_pallet_reach_mm <= 20000,
          "face_template: second_pallet_reach_mm must be in (0, 20000]");
  Require(Share(min_match_score) && Share(min_part_fill) && Share(max_pocket_fill) &&
              Share(min_missing_seen_share),
          "face_template: scores and shares must be in [0, 1]");
  Require(std::isfinite(pocket_inset_mm) && pocket_inset_mm >= 0 && pocket_inset_mm < 40,
          "face_template: pocket_inset_mm must be in [0, 40)");
  Require(Share(photo_min_face_share), "face_template: photo_min_face_share must be in [0, 1]");
  Require(photo_window_px >= 3 && photo_window_px <= 31 && photo_window_px % 2 == 1,
          "face_template: photo_window_px must be odd, in [3, 31]");
  Require(std::isfinite(photo_min_zncc) && photo_min_zncc > 0 && photo_min_zncc <= 1,
          "face_template: photo_min_zncc must be in (0, 1]");
  Require(Positive(photo_max_residual_ratio) && Positive(photo_min_signal_ratio),
          "face_template: photo_max_residual_ratio and photo_min_signal_ratio must be positive");
}

void PocketProbeOptions::Check() const {
  Require(Positive(blocked_depth_mm), "pocket_probe: blocked_depth_mm must be positive");
  Require(Share(min_blocked_share), "pocket_probe: min_blocked_share must be in [0, 1]");
  Require(Positive(probe_cell_mm) && probe_cell_mm <= 20,
          "pocket_probe: probe_cell_mm must be in (0, 20]");
  Require(probe_block_px >= 3 && probe_block_px <= 31,
          "pocket_probe: probe_block_px must be in [3, 31]");
  Require(std::isfinite(probe_min_zncc) && probe_min_zncc > 0 && probe_min_zncc <= 1,
          "pocket_probe: probe_min_zncc must be in (0, 1]");
  Require(std::isfinite(probe_uniqueness) && probe_uniqueness >= 0 && probe_uniqueness < 2,
          "pocket_probe: probe_uniqueness must be in [0, 2)");
  Require(void_sample_px >= 1 && Share(min_void_evidence_share) && Share(min_void_share) &&
              Positive(void_min_signal_ratio) && std::isfinite(void_max_zncc) &&
              void_max_zncc <= 1 && Positive(void_uniqueness_px) &&
              std::isfinite(void_uniqueness) && void_uniqueness >= 0,
          "pocket_probe: void_sample_px must be at least 1, the void shares in [0, 1], "
          "void_min_signal_ratio and void_uniqueness_px positive, void_max_zncc at most 1");
  Require(Share(max_void_brightness), "pocket_probe: max_void_brightness must be in [0, 1]");
  Require(std::isfinite(void_min_residual_ratio) && void_min_residual_ratio >= 1 &&
              std::isfinite(residual_tolerance_px) && residual_tolerance_px >= 0 &&
              residual_tolerance_px <= 5,
          "pocket_probe: void_min_residual_ratio must be at least 1, residual_tolerance_px in "
          "[0, 5]");
  Require(std::isfinite(min_unrelated_share) && min_unrelated_share >= 0,
          "pocket_probe: min_unrelated_share must not be negative");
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
  Require(Positive(later_round_edge_search_px) && later_round_edge_search_px <= 20,
          "refinement: later_round_edge_search_px must be in (0, 20]");
  Require(std::isfinite(cell_inset_px) && cell_inset_px >= 0 && std::isfinite(cell_inset_mm) &&
              cell_inset_mm >= 0,
          "refinement: cell_inset_px and cell_inset_mm must be finite and not negative");
  Require(std::isfinite(round_sigma_floor_share) && round_sigma_floor_share > 0 &&
              round_sigma_floor_share <= 1,
          "refinement: round_sigma_floor_share must be in (0, 1]");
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
  envelope.Check();
  stereo.Check();
  plane.Check();
  face_template.Check();
  pocket_probe.Check();
  Require(pocket_probe.blocked_depth_mm > face_template.void_depth_mm,
          "pocket_probe: blocked_depth_mm must exceed face_template.void_depth_mm (the probe looks "
          "between the two)");
  refinement.Check();
  alignment.Check();
  window_check.Check();
  wide_search.Check();
  Require(std::isfinite(envelope_tolerance_mm) && envelope_tolerance_mm >= 0 &&
              std::isfinite(envelope_tolerance_deg) && envelope_tolerance_deg >= 0,
          "localizer: envelope tolerances must not be negative");
  Require(Share(min_found_score), "localizer: min_found_score must be in [0, 1]");
  Require(Positive(score_edge_share_weight) && score_edge_share_weight <= 10,
          "localizer: score_edge_share_weight must be in (0, 10]");
  Require(std::isfinite(saturation_share_of_full_scale) && saturation_share_of_full_scale > 0.5 &&
              saturation_share_of_full_scale <= 1,
          "localizer: saturation_share_of_full_scale must be in (0.5, 1]");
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
    : options_(options), stereo_(rig, options.stereo, options.envelope) {
  options_.Check();
}

LocalizeResult Localizer::Localize(const cv::Mat& left, const cv::Mat& right,
                                   PalletSide side) const {
  return Localize(left, right, side, DefaultExpectedFaceCenter(options_.envelope, side));
}

LocalizeResult Localizer::Localize(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                   const Eigen::Vector3d& expected) const {
  LocalizeResult result = SearchAndWiden(left, right, side, expected);
  if (options_.truck_from_camera) {
    for (PalletEstimate& pallet : result.pallets) {
      pallet.fork_adjustment = ComputeForkAdjustment(*options_.truck_from_camera, pallet);
    }
  }
  return result;
}

LocalizeResult Localizer::SearchAndWiden(const cv::Mat& left, const cv::Mat& right, PalletSide side,
                                         const Eigen::Vector3d& expected) const {
  SearchInfo info;
  LocalizeResult first = Search(left, right, side, expected, expected, options_.stereo.window,
                                options_.envelope, true, &info);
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
    const double reach_m = std::max(w.depth_mm, options_.envelope.MaxDepthMm()) / 1000.0 +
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
  const EnvelopeOptions& e = options_.envelope;
  EnvelopeOptions wide_envelope = e;
  wide_envelope.misplacement_lateral_mm = std::max(w.lateral_mm, e.MaxLateralMm());
  wide_envelope.truck_side_shift_mm = 0.0;
  wide_envelope.misplacement_vertical_mm = std::max(w.vertical_mm, e.MaxVerticalMm());
  wide_envelope.misplacement_depth_mm = std::max(w.depth_mm, e.MaxDepthMm());
  wide_envelope.truck_travel_mm = 0.0;
  wide.max_window_px = std::max(wide.max_window_px, w.max_window_px);
  SearchInfo wide_info;
  const LocalizeResult second =
      Search(left, right, side, expected, expected, wide, wide_envelope, false, &wide_info);
  with_timings(&first, second, "wide_");
  if (wide_info.matched && !wide_info.at_edge &&
      wide_info.score >= options_.face_template.min_match_score) {
    // Where the wider search saw the face, a search with the options' own window centred there
    // measures it whole (the wider window may cut it); the status judges the pose against the
    // expected position and the options' envelope.
    SearchInfo centred_info;
    LocalizeResult centred =
        Search(left, right, side, wide_info.face_center_m, expected, options_.stereo.window,
               options_.envelope, false, &centred_info);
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
                                 const SearchWindowOptions& window_options,
                                 const EnvelopeOptions& envelope, bool check_window,
                                 SearchInfo* info) const {
  *info = SearchInfo();
  LocalizeResult result;
  result.side = side;
  result.expected_face_center_m = judged;
  locate::ExposureCheck exposure;
  std::string second_pallet;               // a sentence when a second face was seen
  const StereoResult* measured = nullptr;  // the depth stage's result, once it has one
  bool face_plane_found = false;           // the detection found a plane for the face
  bool shown_not_there = false;            // (Verdict::shown_not_there)
  auto finish = [&](Status status, const std::string& message) {
    result.status = status;
    result.message = second_pallet.empty() ? message : message + "; " + second_pallet;
    if (status == Status::kNoPallet && !exposure.problem.empty()) {
      result.status = Status::kBadInput;
      result.message =
          exposure.problem + ": cannot tell whether a pallet is there (" + message + ")";
    } else if (status == Status::kNoPallet && measured != nullptr && check_window &&
               !shown_not_there) {
      CheckSlotIsEmpty(options_, stereo_.rectification(), *measured, exposure.full_scale,
                       options_.stereo.window.Model().Face(side), envelope, expected,
                       face_plane_found, &result);
    }
    // The window's exposure goes with every frame whose window was read; what the camera should
    // change (present) with every frame whose exposure is out of range.
    result.camera_hint = exposure.hint;
    return result;
  };
  auto decided = [&](const locate::Verdict& verdict) {
    shown_not_there = verdict.shown_not_there;
    return finish(verdict.status, verdict.message);
  };
  try {
    const StereoResult stereo = stereo_.Run(left, right, side, expected, window_options, envelope);
    result.timings = stereo.timings;
    result.diagnostics.window = stereo.window;
    // (A window too dark for the depth stage has its exposure checked too.)
    exposure = locate::CheckExposure(options_, stereo.left_rectified_roi, left.depth(),
                                     stereo.window.roi_px);
    if (!stereo.ok) return finish(Status::kBadInput, stereo.message);
    result.diagnostics.disparity_px = stereo.disparity.disparity_px;
    measured = &stereo;
    const LocalizerOptions& o = options_;
    locate::SearchFrame frame(o, stereo_.rectification(), side, stereo, exposure.full_scale,
                              envelope, expected, check_window, &result.timings);

    // Detection: a face plane, the template on it, and the verdict on what was found.
    OrganizedCloud block_cloud;  // the depth stage's cloud with the block evidence, if any
    const locate::Detection detection = locate::DetectFace(frame, &block_cloud);
    const locate::FaceMatch& match = detection.match;
    info->has_plane = face_plane_found = detection.has_plane;
    if (detection.has_plane) {
      info->matched = match.matched;
      info->at_edge = match.matched && match.at_search_edge;
      info->score = match.score;
      info->face_center_m = match.camera_from_pallet.translation();
    }
    const locate::Verdict verdict = locate::JudgeDetection(frame, detection);
    info->other_side = verdict.other_side;
    if (verdict.decided) return decided(verdict);

    // The pose, each pocket's void, the estimate, the pockets behind the face, the score.
    const locate::Refinement refined = locate::RefineDetected(frame, match);
    const locate::PocketVoids voids = locate::ExamineVoids(
        frame, refined.ok ? refined.camera_from_pallet : match.camera_from_pallet);
    if (voids.verdict.decided) return decided(voids.verdict);
    PalletEstimate estimate = locate::MakeEstimate(o, frame.face, match, refined, judged);
    if (refined.ok) result.diagnostics.edge_points_px = refined.edge_points_px;
    const std::vector<std::string> blocked =
        locate::ProbePockets(frame, detection, voids, &estimate);
    estimate.score = locate::ScoreEstimate(frame, match, refined);
    result.pallets.push_back(estimate);
    if (match.second_found) {
      result.pallets.push_back(locate::SecondPallet(o, side, match, judged, &second_pallet));
    }

    // The status. A pose whose score is below min_found_score is not one to act on as measured
    // (a faint face whose refinement may have taken grain lines for its edges: the appearance
    // suite had one 8 mm off at a 0.3 mm 1-sigma): where it is reported all the same (outside the
    // envelope, a blocked pocket), it carries the coarse pose's uncertainty too.
    if (estimate.score < o.min_found_score && refined.ok) {
      locate::AddSharedCovariance(locate::CoarseCovariance(o, frame.face), judged,
                                  &result.pallets[0]);
    }
    const std::string outside = locate::OutsideEnvelope(o, estimate);
    if (!outside.empty()) {
      // The sigma floors hold inside the envelope, where they were measured; beyond it the face
      // is seen from elsewhere, with errors of its own.
      const double floor = o.outside_envelope_sigma_floor_mm / 1000.0;
      Eigen::Matrix<double, 6, 6> position = Eigen::Matrix<double, 6, 6>::Zero();
      position.diagonal().head<3>().setConstant(floor * floor);
      locate::AddSharedCovariance(position, judged, &result.pallets[0]);
    }
    return decided(locate::JudgeEstimate(o, side, estimate, refined, outside, blocked));
  } catch (const InputError& e) {
    // Only what the input caused is bad input; any other exception is a bug, and the caller
    // sees it as one.
    measured = nullptr;
    result.pallets.clear();
    return finish(Status::kBadInput, e.what());
  }
}

}  // namespace pallet
