// The pose of a detected face: the Ceres refinement (again from the edges' alignment where the
// template's pose is too coarse for it), the score, the estimate with its covariance, a second
// face's coarse estimate and the envelope's judgement.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "../core/steady_clock.h"
#include "search_steps.h"

namespace pallet::locate {

double FoundScore(const LocalizerOptions& o, const FaceMatch& match, const Refinement& r,
                  double face_score) {
  const double edge_share =
      r.edge_candidates > 0 ? static_cast<double>(r.edge_observations) / r.edge_candidates : 0.0;
  const double face_term = std::max(match.score, face_score);
  return std::clamp(
      std::sqrt(std::max(0.0, face_term) * std::min(1.0, o.score_edge_share_weight * edge_share)),
      0.0, 1.0);
}

Refinement RefineDetected(SearchFrame& f, const FaceMatch& match) {
  const LocalizerOptions& o = f.options;
  const StereoResult& stereo = f.stereo;
  auto start = SteadyClock::now();
  Refinement refined = o.refinement.enabled
                           ? RefinePose(o.refinement, f.face, f.camera, stereo.left_rectified,
                                        stereo.cloud, o.plane.on_plane_mm,
                                        o.stereo.disparity.tile_size_px, match.camera_from_pallet)
                           : Refinement();
  f.timings->Add("pose_refine", MsSince(start));
  if (!o.refinement.enabled || !o.alignment.enabled ||
      (refined.ok && FoundScore(o, match, refined) >= o.min_found_score)) {
    return refined;
  }
  // The template's pose may be too coarse for the refinement's edge search.
  start = SteadyClock::now();
  AlignmentRange range;
  range.lateral_m = range.vertical_m = range.depth_m = o.alignment.search_mm / 1000.0;
  EdgeAlignment aligned =
      AlignFaceEdges(o.alignment, f.face, f.camera, f.Photo(), match.camera_from_pallet, range);
  // The images through the plane judge the edges only where the aligned pose has all the
  // pockets' edges and most of the face's (not one shifted by a board's height).
  auto trusted = [&](const EdgeAlignment& a) {
    return ShowsFaceEdges(o.alignment, a, o.alignment.max_missing_pocket_side_edges);
  };
  if (!trusted(aligned)) {
    // A strong line beside one long edge (a shadow under the face) can outweigh the others: the
    // template's pose itself, where its edges are all there.
    EdgeAlignment at_start = AlignFaceEdges(o.alignment, f.face, f.camera, f.Photo(),
                                            match.camera_from_pallet, AlignmentRange());
    if (trusted(at_start)) aligned = at_start;
  }
  f.timings->Add("edge_alignment", MsSince(start));
  if (!trusted(aligned)) return refined;
  start = SteadyClock::now();
  Refinement again = RefinePose(o.refinement, f.face, f.camera, stereo.left_rectified, stereo.cloud,
                                o.plane.on_plane_mm, o.stereo.disparity.tile_size_px,
                                aligned.camera_from_pallet, &f.Photo());
  f.timings->Add("aligned_refine", MsSince(start));
  if (again.ok && (!refined.ok || FoundScore(o, match, again) > FoundScore(o, match, refined))) {
    refined = std::move(again);
  }
  return refined;
}

double ScoreEstimate(SearchFrame& f, const FaceMatch& match, const Refinement& refined) {
  const LocalizerOptions& o = f.options;
  double score = FoundScore(o, match, refined);
  if (score >= o.min_found_score || !refined.ok || !o.alignment.enabled) return score;
  // The template's score counts what the depth stage measured of the face; on a faint face the
  // images' own edges at the refined pose stand for it (every pocket edge present in both
  // images, as ShowsPocketEdges counts them, and the share of all the face's edges present).
  const auto start = SteadyClock::now();
  const EdgeAlignment at_pose = AlignFaceEdges(o.alignment, f.face, f.camera, f.Photo(),
                                               refined.camera_from_pallet, AlignmentRange());
  f.timings->Add("edge_evidence", MsSince(start));
  if (ShowsPocketEdges(at_pose, o.alignment.max_missing_pocket_side_edges)) {
    const double edges = static_cast<double>(at_pose.edges_present) / at_pose.edges_seen;
    score = std::max(score, FoundScore(o, match, refined, edges));
  }
  return score;
}

Eigen::Matrix<double, 6, 6> CoarseCovariance(const LocalizerOptions& o, const PalletFace& face) {
  const double cell = o.face_template.cell_mm / 1000.0, depth = o.plane.on_plane_mm / 2000.0;
  const double angle = cell / (face.width_m / 2);
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  covariance.diagonal() << cell * cell, cell * cell, depth * depth, angle * angle, angle * angle,
      angle * angle;
  return covariance;
}

void DeriveFromPose(const Eigen::Vector3d& expected, PalletEstimate* e) {
  const Eigen::Matrix<double, 6, 1> variances = e->covariance.diagonal();
  e->sigma_position_m = variances.head<3>().cwiseSqrt();
  e->sigma_pitch_deg = std::sqrt(variances(3)) * 180.0 / M_PI;
  e->sigma_yaw_deg = std::sqrt(variances(4)) * 180.0 / M_PI;
  e->sigma_roll_deg = std::sqrt(variances(5)) * 180.0 / M_PI;
  e->angles = YawPitchRollFromRotation(e->camera_from_pallet.linear());
  e->offset_from_expected_m = e->camera_from_pallet.translation() - expected;
}

void AddSharedCovariance(const Eigen::Matrix<double, 6, 6>& covariance,
                         const Eigen::Vector3d& judged, PalletEstimate* estimate) {
  estimate->covariance += covariance;
  estimate->frame_correlated_covariance += covariance;
  DeriveFromPose(judged, estimate);
}

PalletEstimate MakeEstimate(const LocalizerOptions& o, const PalletFace& face,
                            const FaceMatch& match, const Refinement& refined,
                            const Eigen::Vector3d& judged) {
  PalletEstimate estimate;
  estimate.coarse_camera_from_pallet = match.camera_from_pallet;
  estimate.template_score = match.score;
  estimate.refined = refined.ok;
  if (refined.ok) {
    estimate.camera_from_pallet = refined.camera_from_pallet;
    estimate.covariance = refined.covariance * refined.correlation_inflation;
    estimate.plane_observations = refined.plane_observations;
    estimate.edge_observations = refined.edge_observations;
  } else {
    estimate.camera_from_pallet = match.camera_from_pallet;
    estimate.covariance = CoarseCovariance(o, face);
  }
  const PoseRefinementOptions& ro = o.refinement;
  const double floors[6] = {
      ro.sigma_floor_lateral_mm / 1000.0,    ro.sigma_floor_vertical_mm / 1000.0,
      ro.sigma_floor_depth_mm / 1000.0,      0.0,
      ro.sigma_floor_yaw_deg * M_PI / 180.0, 0.0};
  for (int i = 0; i < 6; ++i) {
    estimate.covariance(i, i) += floors[i] * floors[i];
    estimate.frame_correlated_covariance(i, i) = floors[i] * floors[i];
  }
  DeriveFromPose(judged, &estimate);
  return estimate;
}

PalletEstimate SecondPallet(const LocalizerOptions& o, PalletSide side, const FaceMatch& match,
                            const Eigen::Vector3d& judged, std::string* sentence) {
  // Reported, not fitted: the template's pose with the coarse pose's uncertainty.
  const PalletFace& face = o.stereo.window.Model().Face(side);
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
  const Eigen::Vector3d at = second.camera_from_pallet.translation() * 1000.0;
  std::ostringstream text;
  text.precision(0);
  text.setf(std::ios::fixed);
  text << "a second " << ToString(side) << " side in the window at (" << at.x() << ", " << at.y()
       << ", " << at.z() << ") mm, reported as pallets[1] (coarse pose, not measured)";
  *sentence = text.str();
  return second;
}

std::string OutsideEnvelope(const LocalizerOptions& o, const PalletEstimate& estimate) {
  const EnvelopeOptions& e = o.envelope;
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
  return outside.str();
}

Verdict JudgeEstimate(const LocalizerOptions& o, PalletSide side, const PalletEstimate& estimate,
                      const Refinement& refined, const std::string& outside,
                      const std::vector<std::string>& blocked) {
  Verdict verdict;
  verdict.decided = true;
  auto judged = [&verdict](Status status, const std::string& message) {
    verdict.status = status;
    verdict.message = message;
    return verdict;
  };
  if (!outside.empty()) {
    return judged(Status::kOutsideEnvelope, "a pallet outside the envelope: " + outside);
  }
  if (!blocked.empty()) {
    std::string text = blocked[0];
    if (blocked.size() > 1) text += "; " + blocked[1];
    return judged(Status::kPocketBlocked, text);
  }
  if (!refined.ok && o.refinement.enabled) {
    return judged(Status::kLowConfidence, "coarse pose only: " + refined.why);
  }
  std::ostringstream message;
  message.precision(2);
  message.setf(std::ios::fixed);
  const double sigma_mm = estimate.sigma_position_m.maxCoeff() * 1000.0;
  if (estimate.score < o.min_found_score || sigma_mm > o.max_sigma_mm) {
    message << "a pallet, but the estimate is too uncertain (score " << estimate.score
            << ", 1-sigma " << sigma_mm << " mm)";
    return judged(Status::kLowConfidence, message.str());
  }
  message << "the " << ToString(side) << " side of a EUR pallet at "
          << Mm(estimate.camera_from_pallet.translation().z());
  return judged(Status::kFound, message.str());
}

}  // namespace pallet::locate
