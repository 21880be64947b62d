// The rack's front beam: its outline found as the strongest near-horizontal step in the left
// image with the beam's face below it, the face plane fitted to the grey levels of the band below
// the outline (the right image warped through the plane), the two joined in 3D.
#include "pallet/rack/beam.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"
#include "../core/require.h"
#include "../core/steady_clock.h"
#include "../core/text.h"
#include "beam_internal.h"

namespace pallet {

Eigen::Vector3d NominalBeamEdgeM(PalletSide side, const EnvelopeOptions& envelope) {
  return {0.0, StandardEurPallet().Face(side).bounds.y_max,
          (envelope.NominalDistanceMm(side) + envelope.beam_setback_mm) / 1000.0};
}

void BeamOptions::Check() const {
  const char* kBeam = "beam: ";
  Require(expected_edge_m.allFinite() && expected_edge_m.z() > 0, kBeam,
          "expected_edge_m must be finite and in front of the camera");
  Require(search_vertical_mm >= 0 && search_depth_mm > 0 && half_width_mm > 0 && face_band_mm > 0,
          kBeam,
          "search_vertical_mm must be >= 0, search_depth_mm, half_width_mm and face_band_mm > 0");
  Require(expected_edge_m.z() - search_depth_mm / 1000.0 > 0.1, kBeam,
          "the search reaches closer than 100 mm to the camera (expected_edge_m.z() - "
          "search_depth_mm)");
  Require(max_outline_slope_deg >= 0 && max_outline_slope_deg <= 20, kBeam,
          "max_outline_slope_deg must be in [0, 20]");
  Require(min_edge_step_grey > 0 && outline_min_step_share > 0 && outline_min_step_share <= 1,
          kBeam, "min_edge_step_grey must be > 0 and outline_min_step_share in (0, 1]");
  Require(max_outline_candidates >= 1 && max_outline_candidates <= 64, kBeam,
          "max_outline_candidates must be in [1, 64]");
  Require(edge_search_px >= 1 && edge_search_px <= 16 && edge_outlier_px > 0, kBeam,
          "edge_search_px must be in [1, 16] and edge_outlier_px > 0");
  Require(min_edge_column_share > 0 && min_edge_column_share <= 1, kBeam,
          "min_edge_column_share must be in (0, 1]");
  Require(plane_inlier_px > 0 && plane_ransac_iterations >= 1 && min_seed_pixels >= 3, kBeam,
          "plane_inlier_px must be > 0, plane_ransac_iterations >= 1, min_seed_pixels >= 3");
  Require(max_face_tilt_deg > 0 && max_face_tilt_deg < 60, kBeam,
          "max_face_tilt_deg must be in (0, 60)");
  Require(min_band_zncc > 0 && min_band_zncc < 1 && peak_offset_px > 0 && peak_share > 0 &&
              peak_share <= 1 && below_share > 0 && below_share <= 1 && above_share > 0 &&
              above_share <= 1,
          kBeam,
          "min_band_zncc must be in (0, 1), peak_offset_px > 0, peak_share, below_share and "
          "above_share in (0, 1]");
  Require(std::isfinite(face_pitch_deg) && std::abs(face_pitch_deg) < 30 &&
              face_pitch_sigma_deg > 0 && face_pitch_sigma_deg < 30 &&
              max_face_pitch_offset_deg > 0 && max_face_pitch_offset_deg <= 90,
          kBeam,
          "face_pitch_deg must be within +-30, face_pitch_sigma_deg in (0, 30) and "
          "max_face_pitch_offset_deg in (0, 90]");
  Require(outline_strip_px >= 2 && max_align_iterations >= 1 && strip_segment_px >= 8, kBeam,
          "outline_strip_px must be >= 2, max_align_iterations >= 1 and strip_segment_px >= 8");
  Require(hidden_min_nearer_mm > 0 && hidden_max_nearer_mm > hidden_min_nearer_mm &&
              hidden_min_zncc > 0 && hidden_min_zncc < 1,
          kBeam,
          "hidden_min_nearer_mm must be > 0, hidden_max_nearer_mm above it and hidden_min_zncc in "
          "(0, 1)");
  Require(min_measured_share_for_no_rack > 0 && min_measured_share_for_no_rack <= 1, kBeam,
          "min_measured_share_for_no_rack must be in (0, 1]");
  Require(target_mean_grey > 0 && target_mean_grey <= 255 && max_saturated_share >= 0 &&
              max_saturated_share <= 1,
          kBeam, "target_mean_grey must be in (0, 255] and max_saturated_share in [0, 1]");
  Require(beam_depth_mm >= 0 && beam_depth_sigma_mm >= 0, kBeam,
          "beam_depth_mm and beam_depth_sigma_mm must be >= 0");
  Require(tile_px >= 1 && edge_run_px >= 1, kBeam, "tile_px and edge_run_px must be >= 1");
  Require(saturated_grey > 0 && saturated_grey <= 255, kBeam, "saturated_grey must be in (0, 255]");
  Require(top_gap_tolerance_px > 0 && edge_position_sigma_px >= 0, kBeam,
          "top_gap_tolerance_px must be > 0 and edge_position_sigma_px >= 0");
  Require(std::isfinite(front_edge_max_face_start_px), kBeam,
          "front_edge_max_face_start_px must be finite");
  Require(std::isfinite(plane_sigma_scale) && plane_sigma_scale >= 1.0, kBeam,
          "plane_sigma_scale must be at least 1");
  Require(smoothing_sigma_px > 0 && smoothing_sigma_px <= 5, kBeam,
          "smoothing_sigma_px must be in (0, 5]");
  Require(max_height_sigma_mm > 0 && max_depth_sigma_mm > 0 && max_yaw_sigma_deg > 0, kBeam,
          "the sigma limits must be > 0");
  Require(upright_inner_mm >= 0 && upright_outer_mm > upright_inner_mm && upright_outer_mm <= 10000,
          kBeam, "upright_inner_mm must be >= 0 and upright_outer_mm above it, at most 10000");
  Require(upright_above_from_mm >= 0 && upright_above_to_mm > upright_above_from_mm &&
              upright_above_to_mm <= 5000 && upright_below_from_mm >= 0 &&
              upright_below_to_mm > upright_below_from_mm && upright_below_to_mm <= 5000 &&
              upright_band_tolerance_mm >= 0 && upright_band_tolerance_mm <= 1000 &&
              upright_min_disparity_sigma_px > 0 && upright_min_disparity_sigma_px <= 10,
          kBeam,
          "the upright bands must be 0 <= from < to <= 5000 mm (upright_above_*, upright_below_*) "
          "upright_band_tolerance_mm in [0, 1000], upright_min_disparity_sigma_px in (0, 10]");
  Require(upright_face_max_mm > upright_face_min_mm && std::abs(upright_face_min_mm) <= 1000 &&
              std::abs(upright_face_max_mm) <= 1000,
          kBeam, "upright_face_min_mm must be below upright_face_max_mm, both within +-1000");
  Require(upright_strip_px >= 3 && upright_strip_px <= 64 && upright_min_rows >= 8 &&
              upright_min_rows <= 4096,
          kBeam, "upright_strip_px must be in [3, 64] and upright_min_rows in [8, 4096]");
  Require(upright_min_contrast_grey > 0 && upright_min_zncc > 0 && upright_min_zncc <= 1 &&
              upright_min_periodicity > 0 && upright_min_periodicity <= 1,
          kBeam,
          "upright_min_contrast_grey must be > 0, upright_min_zncc and upright_min_periodicity "
          "in (0, 1]");
  Require(upright_pitch_min_mm > 0 && upright_pitch_max_mm > upright_pitch_min_mm &&
              upright_pitch_max_mm <= 1000 && upright_max_inset_mm > 0 &&
              upright_max_inset_mm <= 1000,
          kBeam,
          "upright_pitch_min_mm must be > 0, upright_pitch_max_mm above it (at most 1000), "
          "upright_max_inset_mm in (0, 1000]");
  Require(upright_min_step_grey > 0 && upright_min_run_share > 0 && upright_min_run_share <= 1 &&
              upright_run_rows >= 2 && upright_run_rows <= 256,
          kBeam,
          "upright_min_step_grey must be > 0, upright_min_run_share in (0, 1], upright_run_rows "
          "in [2, 256]");
  Require(upright_max_corner_offset_px > 0 && upright_max_corner_offset_px <= 10 &&
              upright_edge_sigma_px >= 0 && upright_edge_sigma_px < 10,
          kBeam,
          "upright_max_corner_offset_px must be in (0, 10] and upright_edge_sigma_px in [0, 10)");
  stereo.Check();
}

namespace {

using namespace beam_internal;

// The beam's frame and the figures reported, from the face plane (a, b, c) and the outline's
// image line v = m u + k, with the edge's origin where it crosses x = origin_x. The outline is
// the top's rear edge, `top_depth_m` behind the face (0 where the camera does not look down on
// the top): the front edge lies that far nearer along the face's normal.
struct BeamGeometry {
  bool ok = false;
  Pose camera_from_beam = Pose::Identity();
  Eigen::Vector4d figures = Eigen::Vector4d::Zero();  // y, z (m), yaw, roll (rad)
};

BeamGeometry Geometry(const Camera& cam, const Eigen::Matrix<double, 5, 1>& theta, double u0,
                      double u1, double origin_x, double top_depth_m) {
  BeamGeometry g;
  const Eigen::Vector3d n = PlaneNormal(cam, theta.head<3>());
  const Eigen::Vector3d unit = n.normalized();
  const double offset = cam.fb / n.norm() + top_depth_m;  // unit . P of the outline's plane
  auto on_plane = [&](double u) {
    const Eigen::Vector3d ray = cam.Ray(u, theta[3] * u + theta[4]);
    return Eigen::Vector3d(ray * (offset / unit.dot(ray)) - unit * top_depth_m);
  };
  const Eigen::Vector3d p0 = on_plane(u0), p1 = on_plane(u1);
  Eigen::Vector3d x = p1 - p0;
  if (!(x.norm() > 1e-9) || !(n.z() > 0) || !(std::abs(x.x()) > 1e-9)) return g;
  x.normalize();
  const Eigen::Vector3d origin = p0 + x * ((origin_x - p0.x()) / x.x());
  Eigen::Vector3d z = n.normalized();
  z = (z - z.dot(x) * x).normalized();
  const Eigen::Vector3d y = z.cross(x);
  g.camera_from_beam.linear().col(0) = x;
  g.camera_from_beam.linear().col(1) = y;
  g.camera_from_beam.linear().col(2) = z;
  g.camera_from_beam.translation() = origin;
  const YawPitchRoll angles = YawPitchRollFromRotation(g.camera_from_beam.linear());
  g.figures << origin.y(), origin.z(), angles.yaw_deg / kDegPerRad, angles.roll_deg / kDegPerRad;
  g.ok = origin.allFinite() && g.camera_from_beam.linear().allFinite();
  return g;
}

struct EdgePose {
  BeamGeometry geometry;
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();  // of BeamGeometry::figures
};

// The beam's frame from the plane and the edge's line, and the covariance of its figures: the
// plane's and the line's (cluster-robust over runs of columns, plus the step's position)
// propagated, and where the outline is the top's rear edge the beam's depth assumed.
EdgePose PoseOfEdge(const BeamOptions& o, const BeamFrame& f, const Outline& outline,
                    double origin_x, bool rear_edge) {
  const cv::Rect& roi = f.roi;
  const double u_ref = roi.x + roi.width / 2.0;
  Eigen::Matrix2d ltl = Eigen::Matrix2d::Zero();
  std::vector<Eigen::Vector2d> run_g;
  int run_index = std::numeric_limits<int>::min();
  for (const Eigen::Vector2d& p : outline.points) {
    const Eigen::Vector2d row(p.x() - u_ref, 1.0);
    ltl += row * row.transpose();
    const int run = static_cast<int>(p.x()) / o.edge_run_px;
    if (run != run_index) {
      run_g.emplace_back(Eigen::Vector2d::Zero());
      run_index = run;
    }
    run_g.back() += row * (p.y() - outline.line.At(p.x()));
  }
  Eigen::Matrix2d to_mk;
  to_mk << 1, 0, -u_ref, 1;
  Eigen::Matrix2d line_cov = to_mk * ClusterCovariance<2>(ltl, run_g) * to_mk.transpose();
  // Where the step found lies from the true edge (the blur, the top's two edges a few pixels
  // apart, the kernel): the same for every column, so on k alone.
  line_cov(1, 1) += o.edge_position_sigma_px * o.edge_position_sigma_px;
  Eigen::Matrix<double, 5, 5> theta_cov = Eigen::Matrix<double, 5, 5>::Zero();
  // The plane's 1-sigma over the band's agreement (BeamOptions::plane_sigma_over_agreement; the
  // outline's band agreed at least min_band_zncc).
  const double agreement =
      o.plane_sigma_over_agreement ? std::max(outline.plane.zncc, o.min_band_zncc) : 1.0;
  const double plane_scale = o.plane_sigma_scale / agreement;
  theta_cov.topLeftCorner<3, 3>() = outline.plane.covariance * (plane_scale * plane_scale);
  theta_cov.bottomRightCorner<2, 2>() = line_cov;

  Eigen::Matrix<double, 5, 1> theta;
  theta << outline.plane.abc, outline.line.m, outline.line.k;
  const double u0 = roi.x, u1 = roi.x + roi.width - 1.0;
  const double top_depth_m = rear_edge ? o.beam_depth_mm / 1000.0 : 0.0;
  EdgePose pose;
  pose.geometry = Geometry(f.cam, theta, u0, u1, origin_x, top_depth_m);
  if (!pose.geometry.ok) return pose;
  Eigen::Matrix<double, 4, 5> jacobian;
  const std::array<double, 5> steps = {1e-7, 1e-7, 1e-4, 1e-7, 1e-4};
  for (int i = 0; i < 5; ++i) {
    Eigen::Matrix<double, 5, 1> plus = theta, minus = theta;
    plus[i] += steps[i];
    minus[i] -= steps[i];
    const BeamGeometry gp = Geometry(f.cam, plus, u0, u1, origin_x, top_depth_m);
    const BeamGeometry gm = Geometry(f.cam, minus, u0, u1, origin_x, top_depth_m);
    jacobian.col(i) = (gp.figures - gm.figures) / (2 * steps[i]);
  }
  pose.covariance = jacobian * theta_cov * jacobian.transpose();
  // The beam's depth assumed: the front edge's height moves with it where the outline is the
  // top's rear edge.
  if (rear_edge) {
    const double step = 1e-3;
    const BeamGeometry deeper = Geometry(f.cam, theta, u0, u1, origin_x, top_depth_m + step);
    const Eigen::Vector4d along_depth = (deeper.figures - pose.geometry.figures) / step;
    const double sigma = o.beam_depth_sigma_mm / 1000.0;
    pose.covariance += along_depth * along_depth.transpose() * sigma * sigma;
  }
  return pose;
}

// The result's pose, 1-sigma, status and message from the edge's pose: found, or
// low_confidence when a 1-sigma is beyond its limit.
void SetPose(const BeamOptions& o, const EdgePose& pose, BeamResult* result) {
  const Eigen::Matrix4d& cov = pose.covariance;
  result->camera_from_beam = pose.geometry.camera_from_beam;
  result->edge_m = result->camera_from_beam.translation();
  result->angles = YawPitchRollFromRotation(result->camera_from_beam.linear());
  result->height_sigma_mm = std::sqrt(std::max(0.0, cov(0, 0))) * 1000.0;
  result->depth_sigma_mm = std::sqrt(std::max(0.0, cov(1, 1))) * 1000.0;
  result->yaw_sigma_deg = std::sqrt(std::max(0.0, cov(2, 2))) * kDegPerRad;
  result->roll_sigma_deg = std::sqrt(std::max(0.0, cov(3, 3))) * kDegPerRad;
  std::ostringstream message;
  message.setf(std::ios::fixed);
  message.precision(1);
  message << "the beam's top front edge at (" << result->edge_m.x() * 1000 << ", "
          << result->edge_m.y() * 1000 << ", " << result->edge_m.z() * 1000 << ") mm, yaw ";
  message.precision(2);
  message << result->angles.yaw_deg << " deg";
  if (std::abs(result->angles.yaw_deg) > o.max_face_tilt_deg) {
    // The fit ran off beyond the turns it starts from (a face with too little texture to hold
    // it): its 1-sigma, taken where it ended, would not say so.
    result->status = Status::kLowConfidence;
    result->message = "cannot tell where the beam is: " + message.str() +
                      " is turned beyond the +-" + Fixed(o.max_face_tilt_deg, 1) +
                      " deg looked for (the face's texture did not hold the fit)";
    return;
  }
  if (std::abs(result->angles.pitch_deg - o.face_pitch_deg) > o.max_face_pitch_offset_deg) {
    // A beam's face is vertical: a plane pitched far from the prior is something else (a board
    // lying on the beam with its face over the beam's face).
    result->status = Status::kLowConfidence;
    result->message = "cannot tell where the beam is: " + message.str() + ", the face found is " +
                      "pitched " + Fixed(result->angles.pitch_deg, 1) + " deg (a beam's face " +
                      Fixed(o.face_pitch_deg, 1) + " +- " + Fixed(o.max_face_pitch_offset_deg, 1) +
                      " deg): not a beam's face, or something lies on it";
    return;
  }
  if (!cov.allFinite() || result->height_sigma_mm > o.max_height_sigma_mm ||
      result->depth_sigma_mm > o.max_depth_sigma_mm ||
      result->yaw_sigma_deg > o.max_yaw_sigma_deg) {
    result->status = Status::kLowConfidence;
    std::ostringstream why;
    why.setf(std::ios::fixed);
    why.precision(2);
    why << "too uncertain to act on: " << message.str() << " with 1-sigma height "
        << result->height_sigma_mm << " mm, depth " << result->depth_sigma_mm << " mm, yaw "
        << result->yaw_sigma_deg << " deg (at most " << o.max_height_sigma_mm << ", "
        << o.max_depth_sigma_mm << ", " << o.max_yaw_sigma_deg << ")";
    result->message = why.str();
    return;
  }
  result->status = Status::kFound;
  result->message = message.str();
}

std::string Mm(double metres) {
  std::ostringstream text;
  text.setf(std::ios::fixed);
  text.precision(1);
  text << metres * 1000.0;
  return text.str();
}

// The verdict of a window without the beam's outline: cannot tell where the edge is (a face
// below a step seen in too few columns), no rack (the window measured, no plane at the beam's
// depths) or cannot tell whether a beam is there.
void NoOutline(const BeamOptions& o, const OutlineSearch& search, size_t candidates,
               double measured, bool seed, int roi_width, BeamResult* result_in) {
  BeamResult& result = *result_in;
  std::ostringstream message;
  if (!search.outline && search.most_edge_columns > 0) {
    message << "cannot tell where the beam's top edge is: a face is below a step across the "
            << "window, but only " << search.most_edge_columns << " of " << roi_width
            << " columns show the step on one line";
    result.status = Status::kLowConfidence;
    result.message = message.str();
    return;
  }
  if (!search.outline) {
    message.precision(3);
    const std::string what = candidates == 0 ? "no step across the window that could be its outline"
                                             : "no step across the window with a face below it (" +
                                                   std::to_string(candidates) + " tried)";
    // No rack only where the depth stage measured the window and found no plane facing the
    // camera at the beam's depths: a plane there is something a frame cannot call "no beam".
    if (measured >= o.min_measured_share_for_no_rack && !seed) {
      result.status = Status::kNoRack;
      message << "no rack beam: " << what << " (the depth stage measured " << measured * 100.0
              << "% of the window)";
    } else {
      result.status = Status::kLowConfidence;
      message << "cannot tell whether a beam is there: " << what
              << "; the depth stage measured only " << measured * 100.0
              << "% of the window and the best face below a step matched " << search.best_seen
              << " (a face without texture cannot be measured)";
    }
    result.message = message.str();
    return;
  }
}

// A window the beam could not be told in: when it is dim or saturated, the camera hint and its
// advice in the message (BeamOptions::target_mean_grey); `depth`: the input's OpenCV depth.
void HintExposure(const BeamOptions& o, const StereoResult& stereo, int depth, BeamResult* r) {
  if (r->status != Status::kLowConfidence || r->left_rectified_roi.empty()) return;
  CameraHint& hint = r->camera_hint;
  // On the sensor's full scale, not the window's brightest level (a dim 16-bit window would
  // otherwise look bright and its brightest pixels saturated): FullScale of the brightest level
  // of the rows rectified, whole rows (more likely to hold a level near the top than the window).
  double lo = 0, hi = 0;
  const bool rows = !stereo.left_rectified.empty() && !stereo.rows_read.empty();
  cv::minMaxLoc(rows ? stereo.left_rectified.rowRange(stereo.rows_read) : r->left_rectified_roi,
                &lo, &hi);
  const double scale = 255.0 / FullScale(depth, hi, o.stereo.input_full_scale_grey);
  hint.exposure_region_px = r->window.roi_px;
  hint.mean_grey = cv::mean(r->left_rectified_roi)[0] * scale;
  hint.saturated_share =
      static_cast<double>(cv::countNonZero(r->left_rectified_roi * scale >= o.saturated_grey)) /
      r->left_rectified_roi.total();
  const bool bright = hint.saturated_share > o.max_saturated_share;
  if (!bright && !(hint.mean_grey < o.target_mean_grey / 2)) return;
  AimExposure(o.target_mean_grey, bright, "the beam's window", &hint);
  std::ostringstream m;
  m.setf(std::ios::fixed);
  m.precision(1);
  m << "; the window is " << (bright ? "saturated" : "dim") << " (mean grey " << hint.mean_grey
    << ", " << hint.saturated_share * 100 << "% saturated): " << hint.advice;
  r->message += m.str();
}

// `image`'s rows `rows` smoothed for the photometric fit (the other rows left unset: only the
// rows read are filled and read, as in the rectified images).
cv::Mat SmoothedRows(const cv::Mat& image, cv::Range rows, const BeamOptions& o) {
  cv::Mat out(image.size(), CV_32F);
  cv::GaussianBlur(image.rowRange(rows), out.rowRange(rows), cv::Size(), o.smoothing_sigma_px,
                   o.smoothing_sigma_px, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace

BeamLocator::BeamLocator(const StereoRig& rig, const BeamOptions& options)
    : options_(options), stereo_(rig, options.stereo) {
  options_.Check();
}

BeamResult BeamLocator::Locate(const cv::Mat& left, const cv::Mat& right) const {
  return Locate(left, right, options_.expected_edge_m);
}

// The depth stage's window for the beam: the stretch looked at, from the highest edge to the
// face band below the lowest, at the nearest and the furthest depth.
SearchWindowOptions BeamLocator::Window(const Eigen::Vector3d& expected) const {
  const BeamOptions& o = options_;
  const Camera cam(stereo_.rectification());
  const double hw = o.half_width_mm / 1000.0, sv = o.search_vertical_mm / 1000.0,
               sd = o.search_depth_mm / 1000.0, band = o.face_band_mm / 1000.0;
  double u_min = 1e18, u_max = -1e18, v_min = 1e18, v_max = -1e18;
  for (double z : {expected.z() - sd, expected.z() + sd}) {
    for (double x : {expected.x() - hw, expected.x() + hw}) {
      for (double y : {expected.y() - sv, expected.y() + sv + band}) {
        u_min = std::min(u_min, cam.cx + cam.f * x / z);
        u_max = std::max(u_max, cam.cx + cam.f * x / z);
        v_min = std::min(v_min, cam.cy + cam.fy * y / z);
        v_max = std::max(v_max, cam.cy + cam.fy * y / z);
      }
    }
  }
  auto pixel = [](double c) {
    constexpr double kLimit = 1 << 24;
    return static_cast<int>(std::clamp(c, -kLimit, kLimit));
  };
  SearchWindowOptions window = o.stereo.window;
  window.roi_override_px =
      cv::Rect(cv::Point(pixel(std::floor(u_min)), pixel(std::floor(v_min))),
               cv::Point(pixel(std::ceil(u_max)) + 1, pixel(std::ceil(v_max)) + 1));
  window.min_disparity_override_px = cam.fb / (expected.z() + sd);
  window.max_disparity_override_px = cam.fb / (expected.z() - sd);
  return window;
}

BeamResult BeamLocator::Locate(const cv::Mat& left, const cv::Mat& right,
                               const Eigen::Vector3d& expected) const {
  const BeamOptions& o = options_;
  BeamResult result;
  std::ostringstream message;
  if (!expected.allFinite() || !(expected.z() - o.search_depth_mm / 1000.0 > 0.1)) {
    result.message = "the expected beam edge must be finite and more than " +
                     Mm(o.search_depth_mm / 1000.0 + 0.1) + " mm in front of the camera";
    return result;
  }
  const Camera cam(stereo_.rectification());
  const StereoResult stereo =
      stereo_.Run(left, right, PalletSide::kShort, expected, Window(expected), stereo_.envelope());
  result.timings = stereo.timings;
  result.window = stereo.window;
  result.left_rectified_roi = stereo.left_rectified_roi;
  if (!stereo.ok) {
    // A frame that could not be read or rectified is bad input; a window the depth stage could
    // not work on (black, or without any texture: a dark slot) shows nothing either way.
    const bool rectified = !stereo.left_rectified_roi.empty();
    result.status = rectified ? Status::kLowConfidence : Status::kBadInput;
    result.message =
        rectified ? "cannot tell whether a beam is there: " + stereo.message : stereo.message;
    HintExposure(o, stereo, left.depth(), &result);
    return result;
  }
  auto start = SteadyClock::now();
  const cv::Rect roi = stereo.disparity.roi_px;
  double lo = 0, hi = 0;
  cv::minMaxLoc(stereo.left_rectified_roi, &lo, &hi);
  const cv::Mat photo_left = SmoothedRows(stereo.left_rectified, stereo.rows_read, o);
  const cv::Mat photo_right = SmoothedRows(stereo.right_rectified, stereo.rows_read, o);
  const BeamFrame f{cam,
                    roi,
                    stereo.left_rectified,
                    stereo.right_rectified,
                    stereo.rows_read,
                    EightBitScale(hi),
                    stereo.disparity.disparity_px,
                    stereo.disparity.valid,
                    photo_left,
                    photo_right,
                    o.saturated_grey};
  result.window_columns = roi.width;

  // The depth stage's plane, where it measured one.
  const std::vector<Sample> samples = ValidSamples(f);
  const double measured = static_cast<double>(samples.size()) / std::max(1, roi.area());
  const std::optional<Eigen::Vector3d> seed = DepthStagePlane(o, f, samples);
  result.timings.Add("beam_seed", MsSince(start));
  start = SteadyClock::now();

  // The outline: the candidate with the face below it and not above it.
  const std::vector<Candidate> candidates = OutlineCandidates(o, f);
  const size_t min_columns = static_cast<size_t>(std::ceil(o.min_edge_column_share * roi.width));
  const OutlineSearch search = FindOutline(o, f, candidates, seed, expected.z(), result.window);
  result.timings.Add("beam_outline", MsSince(start));
  start = SteadyClock::now();
  if (!search.outline) {
    NoOutline(o, search, candidates.size(), measured, seed.has_value(), roi.width, &result);
    HintExposure(o, stereo, left.depth(), &result);
    return result;
  }
  const Outline& outline = *search.outline;
  result.band_zncc = outline.plane.zncc;
  result.edge_columns = static_cast<int>(outline.points.size());
  for (const Eigen::Vector2d& p : outline.points) result.edge_px.emplace_back(p.x(), p.y());

  // Something nearer than the face just above the edge (a pallet's bottom board, a load) hides
  // the edge: what was found is that thing's lower edge.
  const int hidden = HiddenColumns(o, f, outline);
  if (hidden > static_cast<int>(outline.points.size()) / 3) {
    result.status = Status::kLowConfidence;
    message << "cannot tell where the beam's top edge is: something nearer than the beam's face "
            << "lies on it in " << hidden << " of " << outline.points.size()
            << " columns (a pallet or a load on the beam?)";
    result.message = message.str();
    return result;
  }
  result.face_share = MeasuredShare(o, f, outline);

  // Does the camera look down on the beam's top (the line of sight to the outline goes down)?
  // Then the outline is the top's rear edge, unless a line the top's depth above it shows
  // that this one is the front edge (the top lit unlike the face) and that one the rear, or the
  // face's texture starts at the outline rather than the top's height in the image below it.
  const double u_mid = roi.x + (roi.width - 1) / 2.0;
  const bool looks_down = cam.Ray(u_mid, outline.line.At(u_mid)).y() > 0;
  if (looks_down) {
    const int margin = static_cast<int>(std::ceil(result.window.max_disparity_px)) + 3;
    const std::optional<double> face_start = FaceStartPx(o, f, outline, margin);
    result.face_start_px = face_start.value_or(std::numeric_limits<double>::quiet_NaN());
    result.front_edge_seen = FrontEdgeSeen(o, f, candidates, outline, min_columns) ||
                             (face_start && *face_start <= o.front_edge_max_face_start_px);
  }
  const bool rear_edge = looks_down && !result.front_edge_seen;
  const EdgePose pose = PoseOfEdge(o, f, outline, expected.x(), rear_edge);
  if (!pose.geometry.ok) {
    result.status = Status::kLowConfidence;
    result.message =
        "cannot tell where the beam is: its face plane and edge do not meet in front of the camera";
    return result;
  }
  SetPose(o, pose, &result);
  result.timings.Add("beam_pose", MsSince(start));
  if (result.status == Status::kFound && o.find_uprights) {
    start = SteadyClock::now();
    FindUprights(o, stereo_, left, right, f.scale, &result);
    result.timings.Add("beam_uprights", MsSince(start));
  }
  return result;
}

}  // namespace pallet
