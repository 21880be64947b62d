// The pockets of a detected face: each must show its void (seen through by the depth stage, or
// through the images), and the probe behind the face says whether something blocks it.
#include <sstream>

#include <opencv2/core/utility.hpp>

#include "../core/steady_clock.h"
#include "search_steps.h"

namespace pallet::locate {
namespace {

// The verdict of two pockets' voids: both closed at the face is no face; one shown neither open
// nor closed (and not dark beside the face, as in the pallet's shadow) cannot tell.
Verdict JudgeVoids(const PocketProbeOptions& o, const PocketVoids& v,
                   const std::array<bool, 2>& closed, const std::array<bool, 2>& unknown,
                   double solid_grey, double solid_ratio) {
  Verdict verdict;
  std::ostringstream text;
  text.precision(0);
  text.setf(std::ios::fixed);
  const std::array<PocketVoid, 2>& voids = v.voids;
  if (closed[0] && closed[1]) {
    text << "no pallet: a face without pockets (of what was measured inside them, "
         << voids[0].VoidShare() * 100 << "% and " << voids[1].VoidShare() * 100
         << "% lies behind the face; " << voids[0].OnPlaneShare() * 100 << "% and "
         << voids[1].OnPlaneShare() * 100 << "% of them on it)";
    verdict.decided = true;
    verdict.status = Status::kNoPallet;
    verdict.message = text.str();
    verdict.shown_not_there = true;
    return verdict;
  }
  for (int p = 0; p < 2; ++p) {
    if (!unknown[p]) continue;
    text << "cannot tell whether a pallet is there: the " << PocketName(p)
         << " pocket shows no void (evidence for " << voids[p].EvidenceShare() * 100
         << "% of it, at least " << o.min_void_evidence_share * 100 << "% needed, "
         << voids[p].VoidShare() * 100 << "% of that behind the face, at least "
         << o.min_void_share * 100 << "% needed; its inside at "
         << voids[p].mean_grey / std::max(1e-9, solid_grey) * 100
         << "% of the face's brightness, at most " << o.max_void_brightness * 100
         << "% for a shadowed void; the images through the face plane differ there "
         << voids[p].residual.Ratio() / std::max(1.0, solid_ratio) << " times as much as on the "
         << "face, at least " << o.void_min_residual_ratio
         << " needed), so a face with closed pockets would look the same";
    verdict.decided = true;
    verdict.status = Status::kLowConfidence;
    verdict.message = text.str();
    return verdict;
  }
  return verdict;
}

}  // namespace

PocketVoids ExamineVoids(SearchFrame& f, const Pose& pose) {
  const PocketProbeOptions& o = f.options.pocket_probe;
  const FaceTemplateOptions& t = f.options.face_template;
  const auto start = SteadyClock::now();
  PocketVoids result;
  std::array<PocketVoid, 2>& voids = result.voids;
  VoidTest test;
  test.min_signal_ratio = o.void_min_signal_ratio;
  test.max_void_zncc = o.void_max_zncc;
  test.uniqueness_px = o.void_uniqueness_px;
  test.uniqueness = o.void_uniqueness;
  auto examine = [&](const PhotoEvidence* images) {
    for (int p = 0; p < 2; ++p) {
      voids[p] = ExaminePocket(o, t, f.options.plane.on_plane_mm, f.camera, f.stereo.cloud, images,
                               test, pose, f.face.pockets[p]);
    }
  };
  // The solid parts' disagreement through the plane: the reference for the pockets'.
  PlaneResidual solid_residual;
  auto open_by_windows = [&](const PocketVoid& v) {
    return v.EvidenceShare() >= o.min_void_evidence_share && v.VoidShare() >= o.min_void_share;
  };
  // A pocket is closed at the face only on the template's own terms (more than max_pocket_fill
  // of its core on the face plane).
  auto closed = [&](const PocketVoid& v) {
    return !open_by_windows(v) && v.OnPlaneShare() > t.max_pocket_fill;
  };
  auto open = [&](const PocketVoid& v) {
    return open_by_windows(v) || (!closed(v) && solid_residual.samples > 0 &&
                                  OffPlane(o, v.residual, solid_residual.Ratio()));
  };
  // The depth stage's points first; the images only where they do not show both voids.
  examine(nullptr);
  double solid_grey = 0.0;
  if (!open(voids[0]) || !open(voids[1])) {
    for (const FaceRect& rect : f.face.solid_rects) {
      solid_residual.Add(ResidualThroughPlane(f.camera, f.Photo(), pose, rect,
                                              t.pocket_inset_mm / 1000.0 / 2, o.void_sample_px,
                                              o.residual_tolerance_px));
    }
    examine(&f.Photo());
    solid_grey = MeanGrey(f.camera, f.Photo(), pose, f.face.solid_rects,
                          t.pocket_inset_mm / 1000.0 / 2, o.void_sample_px);
  }
  f.timings->Add("pocket_voids", MsSince(start));
  std::array<bool, 2> is_closed{}, unknown{};
  for (int p = 0; p < 2; ++p) {
    is_closed[p] = closed(voids[p]);
    // One neither shown open nor closed is open all the same when its inside is dark beside the
    // face (in the pallet's shadow), and otherwise cannot tell.
    unknown[p] = !open(voids[p]) && !is_closed[p] &&
                 !(solid_grey > 0 && voids[p].mean_grey <= o.max_void_brightness * solid_grey);
  }
  result.verdict = JudgeVoids(o, result, is_closed, unknown, solid_grey, solid_residual.Ratio());
  if (!result.verdict.decided) result.closed_at_face = is_closed;
  return result;
}

std::vector<std::string> ProbePockets(SearchFrame& f, const Detection& d, const PocketVoids& v,
                                      PalletEstimate* estimate) {
  const PocketProbeOptions& o = f.options.pocket_probe;
  const FaceTemplateOptions& t = f.options.face_template;
  const StereoResult& stereo = f.stereo;
  const auto start = SteadyClock::now();
  std::vector<std::string> blocked;
  std::array<double, 2> blocked_shares{0.0, 0.0};
  cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& range) {
    for (int p = range.start; p < range.end; ++p) {
      blocked_shares[p] =
          BlockedPocketShare(o, t, f.camera, stereo.left_rectified, stereo.right_rectified,
                             stereo.rows_read, estimate->camera_from_pallet, f.face.pockets[p]);
    }
  });
  for (int p = 0; p < 2; ++p) {
    PocketEstimate& pocket = estimate->pockets[p];
    const FaceRect& rect = f.face.pockets[p];
    pocket.center_m =
        estimate->camera_from_pallet * Eigen::Vector3d(rect.Center().x(), rect.Center().y(), 0.0);
    pocket.width_m = rect.Width();
    pocket.height_m = rect.Height();
    // (Where the template's occupancy came from the images, what the pocket's core showed of its
    // void: the depth stage's points, and windows that agree uniquely along the row.)
    pocket.face_fill = d.photo_occupancy ? v.voids[p].OnPlaneShare() : d.match.pocket_fill[p];
    pocket.blocked_share = blocked_shares[p];
    pocket.blocked = pocket.face_fill > t.max_pocket_fill || v.closed_at_face[p] ||
                     pocket.blocked_share >= o.min_blocked_share;
    if (!pocket.blocked) continue;
    std::ostringstream text;
    text.precision(0);
    text.setf(std::ios::fixed);
    text << "the " << PocketName(p) << " pocket is blocked (";
    if (pocket.face_fill > t.max_pocket_fill) {
      text << pocket.face_fill * 100 << "% of it closed at the face";
    } else if (v.closed_at_face[p]) {
      text << v.voids[p].OnPlaneShare() * 100 << "% of its inside measured on the face plane";
    } else {
      text << pocket.blocked_share * 100 << "% of it shows a surface within " << o.blocked_depth_mm
           << " mm behind the face";
    }
    text << ")";
    blocked.push_back(text.str());
  }
  f.timings->Add("pocket_probe", MsSince(start));
  return blocked;
}

}  // namespace pallet::locate
