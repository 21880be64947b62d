// The detection of one search: the face plane and the template on the depth stage's cloud, the
// retries where that finds no face (the block evidence, the photo-consistency, the face's
// edges), and the verdict on what was found.
#include <algorithm>
#include <sstream>

#include "../core/steady_clock.h"
#include "pallet/locate/window_check.h"
#include "pallet/stereo/point_cloud.h"
#include "search_steps.h"

namespace pallet::locate {

SearchFrame::SearchFrame(const LocalizerOptions& options_in, const Rectification& rectification,
                         PalletSide side_in, const StereoResult& stereo_in, double full_scale,
                         const EnvelopeOptions& envelope_in, const Eigen::Vector3d& expected_in,
                         bool check_window_in, StageTimings* timings_in)
    : options(options_in),
      rectification(rectification),
      side(side_in),
      model(options_in.stereo.window.Model()),
      face(model.Face(side_in)),
      camera(rectification),
      stereo(stereo_in),
      scale(255.0 / full_scale),
      envelope(envelope_in),
      expected(expected_in),
      check_window(check_window_in),
      timings(timings_in) {
  double solid_area = 0.0;
  for (const FaceRect& r : face.solid_rects) solid_area += r.Width() * r.Height();
  const double px_per_m = camera.f / expected.z();
  face_pixels = solid_area * px_per_m * px_per_m;
}

const PhotoEvidence& SearchFrame::Photo() {
  if (photo_) return *photo_;
  const auto start = SteadyClock::now();
  PhotoEvidence& p = photo_.emplace();
  p.left = stereo.left_rectified;
  p.right = stereo.right_rectified;
  p.rows = stereo.rows_read;
  p.scale = scale;
  const cv::Rect noise_roi =
      stereo.window.roi_px & cv::Rect(0, p.rows.start, p.left.cols, p.rows.end - p.rows.start);
  cv::Mat noise_area;
  p.left(noise_roi).convertTo(noise_area, CV_32F, p.scale);
  p.noise = EstimateNoise(noise_area);
  const FaceTemplateOptions& o = options.face_template;
  p.window_px = o.photo_window_px;
  p.min_zncc = o.photo_min_zncc;
  p.max_residual_ratio = o.photo_max_residual_ratio;
  p.min_signal_ratio = o.photo_min_signal_ratio;
  timings->Add("photo_noise", MsSince(start));
  return p;
}

bool IsFace(const FaceTemplateOptions& o, const Detection& d) {
  const FaceMatch& m = d.match;
  return m.matched && m.score >= o.min_match_score &&
         !(m.pocket_fill[0] > o.max_pocket_fill && m.pocket_fill[1] > o.max_pocket_fill) &&
         m.block_fill >= o.min_part_fill && m.solid_fill >= o.min_part_fill;
}

namespace {

// The face plane on `cloud` and the template on it (timed as the two stages named).
Detection Detect(SearchFrame& f, const OrganizedCloud& cloud, const FacePlaneOptions& plane_options,
                 const char* plane_stage, const char* template_stage, const PhotoEvidence* photo) {
  Detection d;
  d.cloud = &cloud;
  auto start = SteadyClock::now();
  d.has_plane =
      FitFacePlane(plane_options, cloud, f.stereo.window, f.face_pixels, &d.plane, &d.why);
  f.timings->Add(plane_stage, MsSince(start));
  if (!d.has_plane) return d;
  start = SteadyClock::now();
  d.match = MatchFaceTemplate(f.options.face_template, f.options.plane, f.envelope, f.face,
                              f.camera, cloud, d.plane, f.expected, photo);
  f.timings->Add(template_stage, MsSince(start));
  return d;
}

// The face from its outline and its pockets' voids in the images, whatever the depth stage
// measured; its plane is the pose's face.
Detection DetectFromEdges(SearchFrame& f) {
  const auto start = SteadyClock::now();
  Detection d;
  EdgeAlignment alignment;
  d.match = MatchFaceEdges(f.options.alignment, f.options.face_template, f.options.pocket_probe,
                           f.envelope, f.face, f.camera, f.Photo(), f.expected, &alignment);
  f.timings->Add("edge_detection", MsSince(start));
  if (d.match.matched) {
    const Pose& pose = d.match.camera_from_pallet;
    d.has_plane = true;
    d.cloud = &f.stereo.cloud;
    d.plane.normal = pose.linear().col(2);
    d.plane.distance_m = d.plane.normal.dot(pose.translation());
  }
  return d;
}

// Whether the plane the template turned down shows the pallet's other side, scoring higher than
// this side: then `*verdict` is that frame's no_pallet.
bool OtherSideSeen(SearchFrame& f, const Detection& d, Verdict* verdict) {
  const LocalizerOptions& o = f.options;
  if (!o.face_template.recognise_other_side || d.cloud == nullptr) return false;
  const PalletSide other = f.side == PalletSide::kShort ? PalletSide::kLong : PalletSide::kShort;
  const auto start = SteadyClock::now();
  Detection turned = d;
  turned.match =
      MatchFaceTemplate(o.face_template, o.plane, f.envelope, f.model.Face(other), f.camera,
                        *d.cloud, d.plane, f.expected, d.photo_occupancy ? &f.Photo() : nullptr);
  f.timings->Add("other_side", MsSince(start));
  if (!IsFace(o.face_template, turned) || turned.match.score <= d.match.score) return false;
  const char* side_name = ToString(f.side);
  std::ostringstream message;
  message.precision(2);
  message.setf(std::ios::fixed);
  message << "no pallet of the " << side_name << " side: the plane at "
          << Mm(turned.match.camera_from_pallet.translation().z()) << " shows the "
          << ToString(other) << " side of a EUR pallet (template score " << turned.match.score
          << "; the " << side_name << " side's " << d.match.score << ")";
  verdict->decided = true;
  verdict->status = Status::kNoPallet;
  verdict->message = message.str();
  verdict->other_side = true;
  verdict->shown_not_there = true;
  return true;
}

Verdict Decided(Status status, const std::string& message, bool shown_not_there = false) {
  Verdict v;
  v.decided = true;
  v.status = status;
  v.message = message;
  v.shown_not_there = shown_not_there;
  return v;
}

}  // namespace

Detection DetectFace(SearchFrame& f, OrganizedCloud* block_cloud) {
  const LocalizerOptions& o = f.options;
  const StereoResult& stereo = f.stereo;
  Detection detection = Detect(f, stereo.cloud, o.plane, "plane", "face_template", nullptr);
  // (The retries run in the first search only: the wider ones look for a face that the depth
  // stage measured, and their windows are large.) A retry's verdict replaces the earlier one
  // only where it finds a face.
  if (!f.check_window) return detection;
  if (!IsFace(o.face_template, detection) && o.window_check.detection_uses_block_matches) {
    const auto start = SteadyClock::now();
    DisparityMap filled = stereo.disparity;
    int rescued = 0;
    filled.disparity_px = BlockMatchedDisparity(
        o.window_check, stereo.left_rectified, stereo.right_rectified, stereo.rows_read, f.scale,
        stereo.window, stereo.disparity.disparity_px, &rescued);
    f.timings->Add("block_evidence", MsSince(start));
    if (rescued > 0) {
      filled.valid = filled.disparity_px == filled.disparity_px;  // not NaN
      *block_cloud = MakeOrganizedCloud(filled, f.rectification);
      Detection on_blocks =
          Detect(f, *block_cloud, o.plane, "block_plane", "block_face_template", nullptr);
      if (IsFace(o.face_template, on_blocks)) detection = std::move(on_blocks);
    }
  }
  if (!IsFace(o.face_template, detection) && o.face_template.photo_consistency_retry) {
    // A plane from fewer points than the depth stage's own detection needs (on the block
    // evidence's cloud where there is one): the template's photo-consistency then decides
    // whether it is a face.
    FacePlaneOptions plane_options = o.plane;
    plane_options.min_face_share =
        std::min(o.plane.min_face_share, o.face_template.photo_min_face_share);
    Detection by_photo = Detect(f, block_cloud->points_m.empty() ? stereo.cloud : *block_cloud,
                                plane_options, "photo_plane", "photo_face_template", &f.Photo());
    by_photo.photo_occupancy = true;
    if (IsFace(o.face_template, by_photo)) detection = std::move(by_photo);
  }
  if (!IsFace(o.face_template, detection) && o.alignment.enabled && o.alignment.detect_from_edges) {
    Detection by_edges = DetectFromEdges(f);
    if (by_edges.match.matched && IsFace(o.face_template, by_edges))
      detection = std::move(by_edges);
  }
  return detection;
}

Verdict JudgeDetection(SearchFrame& f, const Detection& d) {
  const FaceTemplateOptions& o = f.options.face_template;
  const FaceMatch& match = d.match;
  if (!d.has_plane) return Decided(Status::kNoPallet, "no pallet face: " + d.why);
  if (!match.matched) return Decided(Status::kNoPallet, "no pallet face: " + match.why);
  // A plane the template turned down may be the pallet's other side, turned towards the truck:
  // a face seen where this side's would be shows that no pallet of this side stands there.
  Verdict verdict;
  std::ostringstream message;
  message.precision(2);
  message.setf(std::ios::fixed);
  const char* side_name = ToString(f.side);
  if (match.score < o.min_match_score) {
    if (OtherSideSeen(f, d, &verdict)) return verdict;
    message << "no pallet: the plane at " << Mm(d.plane.distance_m / d.plane.normal.z())
            << " does not look like the " << side_name << " side of a EUR pallet (template score "
            << match.score << ", needs " << o.min_match_score << ")";
    return Decided(Status::kNoPallet, message.str());
  }
  if (match.pocket_fill[0] > o.max_pocket_fill && match.pocket_fill[1] > o.max_pocket_fill) {
    message << "no pallet: a face without pockets (" << match.pocket_fill[0] * 100 << "% and "
            << match.pocket_fill[1] * 100 << "% of the pockets lie in the face plane)";
    // (Fills from windows that agree through the plane are no measure of what closes them.)
    return Decided(Status::kNoPallet, message.str(), !d.photo_occupancy);
  }
  // A part short of the plane is missing only where it was seen behind it; not measured, it
  // may be hidden (a cable in front) or too faint.
  auto unmeasured = [&](double fill, double behind) {
    return fill < o.min_part_fill && behind < o.min_missing_seen_share * (1.0 - fill);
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
    return Decided(Status::kLowConfidence, message.str());
  }
  if (match.block_fill < o.min_part_fill || match.solid_fill < o.min_part_fill) {
    if (OtherSideSeen(f, d, &verdict)) return verdict;
    message << "no pallet: the blocks of the " << side_name << " side are not where the model has "
            << "them (weakest block " << match.block_fill * 100 << "% on the face plane, the face "
            << match.solid_fill * 100 << "%)";
    return Decided(Status::kNoPallet, message.str());
  }
  return verdict;
}

}  // namespace pallet::locate
