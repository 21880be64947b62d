// The detection of last resort: a face the depth stage could not measure (painted, faint, dim)
// found from its edges alone (AlignFaceEdges over the template's whole search range), its
// pockets' voids and its solid parts judged through the images.
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <vector>

#include "locate_internal.h"

namespace pallet::locate {
namespace {

// A part's residual through the plane counts with at least this many samples (fewer are the
// corners of a part cut by the rows read).
constexpr int kMinPartSamples = 20;

}  // namespace

FaceMatch MatchFaceEdges(const EdgeAlignmentOptions& o, const FaceTemplateOptions& face_template,
                         const PocketProbeOptions& pocket_probe, const EnvelopeOptions& envelope,
                         const PalletFace& face, const Camera& camera, const PhotoEvidence& images,
                         const Eigen::Vector3d& expected_center_m, EdgeAlignment* alignment) {
  FaceMatch match;
  const double beyond = face_template.search_beyond_envelope_mm / 1000.0;
  AlignmentRange range;
  range.lateral_m = envelope.MaxLateralMm() / 1000.0 + beyond;
  range.vertical_m = envelope.MaxVerticalMm() / 1000.0 + beyond;
  range.depth_m = envelope.MaxDepthMm() / 1000.0 + beyond;
  range.yaw_rad = (envelope.pallet_yaw_deg + o.coarse_yaw_step_deg) * M_PI / 180.0;
  Pose start = Pose::Identity();
  start.translation() = expected_center_m;
  *alignment = AlignFaceEdges(o, face, camera, images, start, range);
  const EdgeAlignment& a = *alignment;
  std::ostringstream why;
  why.precision(0);
  why.setf(std::ios::fixed);
  if (!a.ok) {
    match.why = "the face's edges leave the rows the depth stage read";
    return match;
  }
  const Pose& pose = a.camera_from_pallet;
  match.camera_from_pallet = pose;
  match.at_search_edge = a.at_search_edge;
  // Every pocket edge, and most of the face's edges, show a step in both images.
  const double edge_share =
      a.edges_seen > 0 ? static_cast<double>(a.edges_present) / a.edges_seen : 0.0;
  match.score = edge_share;
  // (No missing edge here: without the depth stage's face the edges are all the evidence.)
  if (!ShowsFaceEdges(o, a, 0)) {
    why << "the face's outline is not in the images (" << a.edges_present << " of " << a.edges_seen
        << " edges, " << a.pocket_edges_present << " of " << a.pocket_edges_seen
        << " pocket edges)";
    match.why = why.str();
    return match;
  }
  // The images through the face plane: the solid parts must not lie off it.
  const Eigen::Vector3d n = pose.linear().col(2);
  const double distance = n.dot(pose.translation());
  auto judge_rect = [&](const FaceRect& rect, int* agree, int* disagree, int* judged) {
    *agree = *disagree = *judged = 0;
    const Eigen::Vector2d c0 = camera.Project(pose * Eigen::Vector3d(rect.x_min, rect.y_min, 0));
    const Eigen::Vector2d c1 = camera.Project(pose * Eigen::Vector3d(rect.x_max, rect.y_max, 0));
    const int step = o.photo_sample_px;
    for (int v = static_cast<int>(std::ceil(std::min(c0.y(), c1.y())));
         v <= static_cast<int>(std::max(c0.y(), c1.y())); v += step) {
      for (int u = static_cast<int>(std::ceil(std::min(c0.x(), c1.x())));
           u <= static_cast<int>(std::max(c0.x(), c1.x())); u += step) {
        const double along = n.dot(camera.Ray(u, v));
        if (along <= 1e-6) continue;
        const PhotoVerdict verdict =
            JudgePhoto(images, u, v, camera.fb * along / distance, o.photo_min_signal_ratio);
        if (verdict == PhotoVerdict::kUnknown) continue;
        ++*judged;
        (verdict == PhotoVerdict::kAgrees ? *agree : *disagree)++;
      }
    }
  };
  // (The pockets' voids are examined for every detection, in the localizer.)
  const double inset = face_template.pocket_inset_mm / 1000.0;
  int agree = 0, disagree = 0, judged = 0;
  for (const FaceRect& rect : face.solid_rects) {
    int a_r = 0, d_r = 0, j_r = 0;
    judge_rect(rect.Inset(inset), &a_r, &d_r, &j_r);
    agree += a_r;
    disagree += d_r;
    judged += j_r;
  }
  if (judged >= std::max(1, o.min_textured_windows) &&
      static_cast<double>(disagree) / judged > o.max_solid_disagree_share) {
    why << "the face's boards and blocks do not lie on one plane (" << 100.0 * disagree / judged
        << "% of their textured windows off it)";
    match.why = why.str();
    return match;
  }
  // Each part on the plane: the images through it differ by less than void_min_residual_ratio
  // times as much as through the face's parts do (their median), or by much less than unrelated
  // pixels do (a textured part a little off in depth).
  std::vector<PlaneResidual> parts;
  std::vector<double> ratios;
  for (const FaceRect& rect : face.solid_rects) {
    const PlaneResidual r =
        ResidualThroughPlane(camera, images, pose, rect, inset / 2, pocket_probe.void_sample_px,
                             pocket_probe.residual_tolerance_px);
    if (r.samples < kMinPartSamples) continue;
    parts.push_back(r);
    ratios.push_back(r.Ratio());
  }
  if (!ratios.empty()) {
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    const double reference = std::max(1.0, ratios[ratios.size() / 2]);
    for (const PlaneResidual& part : parts) {
      if (OffPlane(pocket_probe, part, reference)) {
        why << "a part of the face lies off its plane (the images through it differ "
            << part.Ratio() / reference << " times as much as through the face's parts, "
            << 100 * part.ShareOfUnrelated() << "% of what unrelated pixels do)";
        match.why = why.str();
        return match;
      }
    }
  }
  match.solid_fill = judged >= std::max(1, o.min_textured_windows)
                         ? 1.0 - static_cast<double>(disagree) / judged
                         : 1.0;
  match.block_fill = match.solid_fill;
  match.matched = true;
  return match;
}

}  // namespace pallet::locate
