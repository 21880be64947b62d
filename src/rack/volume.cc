// The free-volume check: the depth stage over the box's image at a reduced scale, each pixel's
// line of sight followed through the box (volume.h says how it is judged).
#include "pallet/rack/volume.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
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
#include "pallet/core/rectified_camera.h"
#include "pallet/stereo/image_noise.h"
#include "volume_behind.h"
#include "volume_right_view.h"
#include "volume_sight.h"

namespace pallet {

const char* ToString(VolumeStatus status) {
  switch (status) {
    case VolumeStatus::kFree:
      return "free";
    case VolumeStatus::kOccupied:
      return "occupied";
    case VolumeStatus::kCannotTell:
      return "cannot_tell";
    case VolumeStatus::kBadInput:
      return "bad_input";
  }
  return "unknown";
}

DisparityOptions VolumeDisparityOptions() {
  DisparityOptions o;
  o.block_size_px = 15;
  return o;
}

void VolumeOptions::Check() const {
  const char* kVolume = "volume: ";
  beam.Check();
  disparity.Check();
  Require(std::isfinite(front_overhang_mm) && std::abs(front_overhang_mm) <= 1000 &&
              std::isfinite(floor_clearance_mm) && std::abs(floor_clearance_mm) <= 1000 &&
              std::isfinite(lateral_offset_mm) && std::abs(lateral_offset_mm) <= 5000,
          kVolume,
          "front_overhang_mm and floor_clearance_mm must be within +-1000, lateral_offset_mm "
          "within +-5000");
  Require(matching_scale == 1 || matching_scale == 2 || matching_scale == 4, kVolume,
          "matching_scale must be 1, 2 or 4");
  Require(background_reach_mm > 0 && background_reach_mm <= 50000 && foreground_reach_mm >= 0 &&
              foreground_reach_mm <= 1000,
          kVolume,
          "background_reach_mm must be in (0, 50000] and foreground_reach_mm in [0, 1000]");
  Require(max_window_px > 0 && max_disparity_range_px > 0 && max_disparity_range_px <= 1024,
          kVolume, "max_window_px must be > 0 and max_disparity_range_px in (0, 1024]");
  Require(inside_margin_mm >= 0 && inside_margin_mm <= 500 && floor_margin_mm >= 0 &&
              floor_margin_mm <= 500 && depth_margin_px >= 0 && depth_margin_px <= 10,
          kVolume,
          "inside_margin_mm and floor_margin_mm must be in [0, 500] and depth_margin_px in "
          "[0, 10]");
  Require(behind_block_px >= 3 && behind_block_px <= 21 && behind_block_px % 2 == 1 &&
              behind_cost_ratio > 0 && behind_cost_ratio <= 1 && behind_margin_px >= 0 &&
              behind_margin_px <= 10 && behind_min_gradient_grey >= 0 &&
              behind_min_texture_noise >= 0 && behind_min_separation_noise >= 0,
          kVolume,
          "behind_block_px must be odd, 3..21, behind_cost_ratio in (0, 1], behind_margin_px in "
          "[0, 10], behind_min_gradient_grey, behind_min_texture_noise and "
          "behind_min_separation_noise >= 0");
  Require(occlusion_tolerance_px >= 0 && occlusion_tolerance_px <= 20 && occlusion_block_px >= 3 &&
              occlusion_block_px <= 21 && occlusion_block_px % 2 == 1 && occlusion_max_zncc > 0 &&
              occlusion_max_zncc <= 1 && occlusion_min_texture_noise >= 0,
          kVolume,
          "occlusion_tolerance_px must be in [0, 20], occlusion_block_px odd, 3..21, "
          "occlusion_max_zncc in (0, 1] and occlusion_min_texture_noise >= 0");
  Require(min_object_area_px >= 1 && small_object_mm > 0, kVolume,
          "min_object_area_px must be >= 1 and small_object_mm > 0");
  Require(target_mean_grey > 0 && target_mean_grey <= 255 && max_saturated_share >= 0 &&
              max_saturated_share <= 1 && saturation_share_of_full_scale > 0 &&
              saturation_share_of_full_scale <= 1,
          kVolume,
          "target_mean_grey must be in (0, 255], max_saturated_share in [0, 1] and "
          "saturation_share_of_full_scale in (0, 1]");
  Require(floor_margin_depth_mm >= 0 && floor_margin_depth_mm <= 10000, kVolume,
          "floor_margin_depth_mm must be in [0, 10000]");
  Require(match_reach_px >= 0 && match_reach_px <= 50 && floor_margin_mm < smallest_object_mm,
          kVolume,
          "match_reach_px must be in [0, 50] and floor_margin_mm less than smallest_object_mm");
  Require(rim_block_px >= 3 && rim_block_px <= 21 && rim_block_px % 2 == 1 && rim_reach_px >= 0 &&
              rim_reach_px <= match_reach_px,
          kVolume, "rim_block_px must be odd, 3..21, and rim_reach_px in [0, match_reach_px]");
  Require(right_view_behind_px >= 0 && right_view_behind_px <= 10, kVolume,
          "right_view_behind_px must be in [0, 10]");
  Require(photo_edge_px >= 0 && photo_edge_px <= 50 && photo_sigmas >= 0 && photo_sigmas <= 100 &&
              photo_depth_extent >= 0 && photo_depth_extent <= 10 && photo_min_pixels >= 4 &&
              photo_max_tests >= 0,
          kVolume,
          "photo_edge_px must be in [0, 50], photo_sigmas in [0, 100], photo_depth_extent in "
          "[0, 10], photo_min_pixels >= 4 and photo_max_tests >= 0");
  Require(min_in_view_share > 0 && min_in_view_share <= 1 && min_measured_share > 0 &&
              min_measured_share <= 1 && smallest_object_mm > 0 && flat_object_width_mm > 0 &&
              flat_object_height_mm > 0,
          kVolume,
          "min_in_view_share and min_measured_share must be in (0, 1], smallest_object_mm, "
          "flat_object_width_mm and flat_object_height_mm > 0");
}

namespace {

using Camera = RectifiedCamera;
using Sight = VolumeResult::Sight;
using volume_internal::Corners;
using volume_internal::FloorMarginM;
using volume_internal::Follow;
using volume_internal::InViewShare;
using volume_internal::Passage;
using volume_internal::RightView;
using volume_internal::SightMap;
using volume_internal::Through;

// The most a box may be: a side of 20 m, its nearest corner 0.1 m in front of the camera.
constexpr double kMaxBoxSideM = 20.0;
constexpr double kMinBoxDepthM = 0.1;

// The groups of pixels that see into the box, largest first; the groups too small to be an
// object become unmeasured (the depth stage's outliers).
std::vector<VolumeObject> Objects(const VolumeOptions& o, const VolumeBox& box, SightMap* map) {
  cv::Mat inside = map->sight == Sight::kInside;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(inside, labels, stats, centroids, 8, CV_32S);
  const double area = static_cast<double>(map->scale) * map->scale;
  std::vector<VolumeObject> objects(n);
  std::vector<Eigen::Vector3d> sum(n, Eigen::Vector3d::Zero());
  for (int i = 1; i < n; ++i) {
    objects[i].pixels = static_cast<int>(stats.at<int>(i, cv::CC_STAT_AREA) * area);
    objects[i].min_mm.setConstant(std::numeric_limits<double>::infinity());
    objects[i].max_mm.setConstant(-std::numeric_limits<double>::infinity());
  }
  for (int y = 0; y < labels.rows; ++y) {
    const int* label = labels.ptr<int>(y);
    const cv::Vec3f* point = map->points_box_mm.ptr<cv::Vec3f>(y);
    uint8_t* sight = map->sight.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x) {
      const int l = label[x];
      if (l == 0) continue;
      if (objects[l].pixels < o.min_object_area_px) {
        sight[x] = Sight::kUnmeasured;
        continue;
      }
      const Eigen::Vector3d q(point[x][0], point[x][1], point[x][2]);
      objects[l].min_mm = objects[l].min_mm.cwiseMin(q);
      objects[l].max_mm = objects[l].max_mm.cwiseMax(q);
      sum[l] += q;
    }
  }
  std::vector<VolumeObject> kept;
  for (int i = 1; i < n; ++i) {
    VolumeObject& object = objects[i];
    if (object.pixels < o.min_object_area_px) continue;
    object.size_mm = object.max_mm - object.min_mm;
    const double count = stats.at<int>(i, cv::CC_STAT_AREA);
    object.center_m = box.camera_from_volume * (sum[i] / count / 1000.0);
    object.kind = object.size_mm.maxCoeff() < o.small_object_mm ? "something small" : "an object";
    const int s = map->scale;
    object.bounds_px =
        cv::Rect((map->roi.x + stats.at<int>(i, cv::CC_STAT_LEFT)) * s,
                 (map->roi.y + stats.at<int>(i, cv::CC_STAT_TOP)) * s,
                 stats.at<int>(i, cv::CC_STAT_WIDTH) * s, stats.at<int>(i, cv::CC_STAT_HEIGHT) * s);
    kept.push_back(object);
  }
  std::sort(kept.begin(), kept.end(),
            [](const VolumeObject& a, const VolumeObject& b) { return a.pixels > b.pixels; });
  return kept;
}

// Whether `q` lies inside the quad (its corners in order around it, either way round), or
// within `slack` of its edges.
bool InsideQuad(const std::array<Eigen::Vector2d, 4>& quad, const Eigen::Vector2d& q,
                double slack) {
  int sign = 0;
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector2d a = quad[c], b = quad[(c + 1) % 4];
    const Eigen::Vector2d edge = b - a, to = q - a;
    const double distance = (edge.x() * to.y() - edge.y() * to.x()) / std::max(edge.norm(), 1e-9);
    if (std::abs(distance) <= slack) continue;
    const int side = distance > 0 ? 1 : -1;
    if (sign != 0 && side != sign) return false;
    sign = side;
  }
  return true;
}

// Where an object without texture could stand unseen, at matching scale: its image less the
// reach (match_reach_px: how far a block fills it in from a textured surface behind it) at each
// side lies in `core`, the hidden or unmeasured pixels; with the rim check, its image less
// rim_reach_px at each side lies in `rim`, the core and the seen pixels near it that a small
// block did not see through (LookAtTheRims). Without the rim check both are the same.
struct Unseen {
  cv::Mat core, rim;  // CV_8U, the map's size
  double reach_px = 0, rim_reach_px = 0;
  // An image of `size` full-size pixels less each reach at each side (at least 1 px).
  cv::Size Core(cv::Size2d size) const { return Less(size, reach_px); }
  cv::Size Rim(cv::Size2d size) const { return Less(size, rim_reach_px); }
  static cv::Size Less(cv::Size2d size, double reach) {
    return cv::Size(static_cast<int>(std::max(1.0, std::floor(size.width) - 2 * reach)),
                    static_cast<int>(std::max(1.0, std::floor(size.height) - 2 * reach)));
  }
};

// The chessboard distance of each unseen pixel (at matching scale) to the nearest pixel that is
// not unseen (beyond the window's border too: a patch beyond the image is what in_view_share
// covers): a pixel at distance k is the centre of an unseen square of 2k - 1 pixels.
cv::Mat UnseenDistance(const cv::Mat& unseen) {
  cv::Mat padded;
  cv::copyMakeBorder(unseen, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat distance;
  cv::distanceTransform(padded, distance, cv::DIST_C, 3);
  return distance(cv::Rect(1, 1, unseen.cols, unseen.rows)).clone();
}

// The side (full-size pixels) of the largest square that fits in the box's image where it was
// not seen (`distance`: UnseenDistance, at matching scale `scale`).
int LargestUnseenSquare(const cv::Mat& distance, int scale) {
  double most = 0;
  cv::minMaxLoc(distance, nullptr, &most);
  return most > 0 ? static_cast<int>(std::lround(2 * most - 1)) * scale : 0;
}

// Whether a rectangle of `core_px` in the unseen core and of `rim_px` in its rim (full size; the
// same centre) has its centre on the segment from `a` to `b` (full-size pixels), the masks at
// matching scale `scale`, their window at `roi`; `centre` gets where (full size). A centre that
// `ruled_out` (when given) rules out is passed over.
bool UnseenOnSegment(const Unseen& unseen_masks, const cv::Rect& roi, int scale, cv::Size core_px,
                     cv::Size rim_px, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                     const std::function<bool(const Eigen::Vector2d&)>& ruled_out,
                     Eigen::Vector2d* centre) {
  const cv::Mat& unseen = unseen_masks.rim;
  const cv::Size core_kernel(std::max(1, core_px.width / scale),
                             std::max(1, core_px.height / scale));
  const cv::Size kernel(std::max(1, rim_px.width / scale), std::max(1, rim_px.height / scale));
  auto map = [&](const Eigen::Vector2d& q) {  // full size to the map's pixels
    return Eigen::Vector2d((q.x() + 0.5) / scale - 0.5 - roi.x,
                           (q.y() + 0.5) / scale - 0.5 - roi.y);
  };
  const Eigen::Vector2d ma = map(a), mb = map(b);
  const int top = static_cast<int>(std::floor(std::min(ma.y(), mb.y()))) - kernel.height / 2 - 2;
  const int bottom = static_cast<int>(std::ceil(std::max(ma.y(), mb.y()))) + kernel.height / 2 + 3;
  const cv::Range rows(std::max(0, top), std::min(unseen.rows, bottom));
  if (rows.size() < kernel.height || unseen.cols < kernel.width) return false;
  cv::Mat eroded, core;
  cv::erode(unseen.rowRange(rows), eroded, cv::getStructuringElement(cv::MORPH_RECT, kernel),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::erode(unseen_masks.core.rowRange(rows), core,
            cv::getStructuringElement(cv::MORPH_RECT, core_kernel), cv::Point(-1, -1), 1,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  eroded &= core;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min(ma.x(), mb.x()))));
  const int x1 = std::min(unseen.cols - 1, static_cast<int>(std::ceil(std::max(ma.x(), mb.x()))));
  for (int x = x0; x <= x1; ++x) {
    const double along = std::abs(mb.x() - ma.x()) > 1e-9 ? (x - ma.x()) / (mb.x() - ma.x()) : 0.0;
    const int y =
        static_cast<int>(std::lround(ma.y() + std::clamp(along, 0.0, 1.0) * (mb.y() - ma.y()))) -
        rows.start;
    for (int dy = -1; dy <= 1; ++dy) {
      if (y + dy >= 0 && y + dy < eroded.rows && eroded.at<uint8_t>(y + dy, x)) {
        *centre = Eigen::Vector2d((roi.x + x + 0.5) * scale - 0.5,
                                  (roi.y + rows.start + y + dy + 0.5) * scale - 0.5);
        if (!ruled_out || !ruled_out(*centre)) return true;
      }
    }
  }
  return false;
}

// Whether something `width` wide lying on the box's floor with its front face at depth t (box
// frame), its centre anywhere across the box within hx of the middle, could have the image of
// its face's part `part` high above the floor's margin `floor_margin` unseen, less the reach at
// each side, the image taken at camera depth `deepest`, and the right view (when given) not
// ruling that part of its face out there: that image's size in *size (full size) and, where so,
// its centre in *centre.
bool UnseenOnTheFloor(const Camera& cam, const VolumeBox& box, const Unseen& unseen,
                      const RightView* right, const cv::Rect& roi, int scale, double hx, double t,
                      double width, double part, double floor_margin, double deepest,
                      cv::Size* size, Eigen::Vector2d* centre) {
  const double centre_y = box.size_m.y() / 2 - floor_margin - part / 2;
  const Eigen::Vector3d left = box.camera_from_volume * Eigen::Vector3d(-hx, centre_y, t);
  const Eigen::Vector3d right_end = box.camera_from_volume * Eigen::Vector3d(hx, centre_y, t);
  const cv::Size2d image(width * cam.f / deepest, part * cam.fy / deepest);
  *size = unseen.Core(image);
  std::function<bool(const Eigen::Vector2d&)> ruled_out;
  if (right) {
    ruled_out = [&](const Eigen::Vector2d& c) {
      return right->RulesOut(t, c, Eigen::Vector2d(width, part));
    };
  }
  return UnseenOnSegment(unseen, roi, scale, *size, unseen.Rim(image), cam.Project(left),
                         cam.Project(right_end), ruled_out, centre);
}

// The image (full-size pixels) of the rectangle x in [-hx, hx], y in [y0, y1] of the box's
// cross-section at depth t (box frame), corners in order around it, and the largest camera depth
// of its corners; false when a corner is not in front of the camera.
bool CrossSectionImage(const Camera& cam, const VolumeBox& box, double hx, double y0, double y1,
                       double t, std::array<Eigen::Vector2d, 4>* quad, double* deepest) {
  *deepest = 0;
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d p =
        box.camera_from_volume * Eigen::Vector3d(c == 0 || c == 3 ? -hx : hx, c < 2 ? y0 : y1, t);
    if (!(p.z() > 0)) return false;
    *deepest = std::max(*deepest, p.z());
    (*quad)[c] = cam.Project(p);
  }
  return true;
}

// Where in the box a cube of smallest_object_mm could stand with its image unseen: every place
// with the cube inside the box (its front face from the box's front to its far end, in steps of
// half the cube). Anywhere in the box, its front face's image must be unseen; resting on the
// box's floor, only the part above the floor's margin there (FloorMarginM: below it a measured
// point passes for the floor). Each image is taken the reach smaller at each side in the unseen
// core, and the rim's reach smaller in its rim (Unseen); a place the right view (when given)
// rules out is passed over. Fills the result's hiding place.
void FindHidingPlace(const VolumeOptions& o, const Camera& cam, const VolumeBox& box,
                     const Unseen& unseen, const RightView* right, const cv::Mat& distance,
                     const cv::Rect& roi, int scale, VolumeResult* r) {
  // (A box smaller than the cube: an object of that size reaching into it hides in its image as
  // a cube of the box's smallest side would.)
  const double side = std::min(o.smallest_object_mm / 1000.0, box.size_m.minCoeff());
  const Eigen::Vector3d half = box.size_m / 2;
  r->hiding_place_found = false;
  r->smallest_object_image_px = 0;
  // The unseen squares' centres (full size) and sides (full size) in the core and in the rim, of
  // those that could hold the smallest image looked for (the cube's at the far end, less the
  // reaches).
  struct Candidate {
    Eigen::Vector2d centre;
    double side_px, rim_side_px;
  };
  std::vector<Candidate> candidates;
  const double far_image =
      side * cam.f / (box.camera_from_volume * Eigen::Vector3d(0, 0, half.z())).z();
  const cv::Size least = unseen.Core(cv::Size2d(far_image, far_image));
  const cv::Size rim_least = unseen.Rim(cv::Size2d(far_image, far_image));
  const cv::Mat rim_distance =
      unseen.rim.data == unseen.core.data ? distance : UnseenDistance(unseen.rim);
  for (int y = 0; y < distance.rows; ++y) {
    const float* d = distance.ptr<float>(y);
    const float* e = rim_distance.ptr<float>(y);
    for (int x = 0; x < distance.cols; ++x) {
      const double square = (2.0 * d[x] - 1) * scale, rim_square = (2.0 * e[x] - 1) * scale;
      if (d[x] > 0 && square >= least.width && rim_square >= rim_least.width) {
        candidates.push_back(
            {Eigen::Vector2d((roi.x + x + 0.5) * scale - 0.5, (roi.y + y + 0.5) * scale - 0.5),
             square, rim_square});
      }
    }
  }
  const int steps = static_cast<int>(std::ceil((box.size_m.z() - side) / (side / 2)));
  const double hx = half.x() - side / 2, hy = half.y() - side / 2;
  for (int i = 0; i <= steps; ++i) {
    // The cube's front face at depth t (box frame), its centre anywhere in the face rectangle
    // that keeps the cube inside the box.
    const double t = std::min(-half.z() + i * side / 2, half.z() - side);
    std::array<Eigen::Vector2d, 4> quad;
    double deepest = 0;
    if (!CrossSectionImage(cam, box, hx, -hy, hy, t, &quad, &deepest)) {
      r->hiding_place_found = true;  // behind the camera (Check refuses such a box): not ruled out
      return;
    }
    const int image = static_cast<int>(std::floor(side * cam.f / deepest));
    auto found = [&](const Eigen::Vector2d& centre, cv::Size size) {
      r->hiding_place_found = true;
      r->hiding_place_depth_mm = (t + half.z()) * 1000.0;
      r->smallest_object_image_px = image;
      r->hiding_place_px = cv::Rect(static_cast<int>(std::lround(centre.x() - size.width / 2.0)),
                                    static_cast<int>(std::lround(centre.y() - size.height / 2.0)),
                                    size.width, size.height);
    };
    const cv::Size needed = unseen.Core(cv::Size2d(image, image));
    const cv::Size rim_needed = unseen.Rim(cv::Size2d(image, image));
    for (const Candidate& c : candidates) {
      if (c.side_px >= needed.width && c.rim_side_px >= rim_needed.width &&
          InsideQuad(quad, c.centre, 1.0) &&
          !(right && right->RulesOut(t, c.centre, Eigen::Vector2d(side, side)))) {
        found(c.centre, needed);
        return;
      }
    }
    // On the floor: the part of its face above the floor's margin, its centre on a line across
    // the box at that depth.
    const double floor_margin = FloorMarginM(o, half, t, t + side);
    cv::Size part;
    Eigen::Vector2d centre;
    if (UnseenOnTheFloor(cam, box, unseen, right, roi, scale, hx, t, side, side - floor_margin,
                         floor_margin, deepest, &part, &centre)) {
      found(centre, part);
      return;
    }
  }
  r->smallest_object_image_px = static_cast<int>(std::floor(far_image));
}

// Whether a board lying flat (flat_object_width_mm along the box's width, flat_object_height_mm
// high) could lie in the box with the image of its front face unseen, less the reach at each
// side, its front face from the box's front to its far end in steps of the board's height:
// anywhere above the floor's margin there (FloorMarginM), its whole face; lying on the floor,
// the part of its face above that margin (below it a measured point passes for the floor; over
// the beams, with floor_margin_mm of 20, none). `unseen` at matching scale, its window at `roi`.
bool BoardCouldHide(const VolumeOptions& o, const Camera& cam, const VolumeBox& box,
                    const Unseen& unseen, const RightView* right, const cv::Rect& roi, int scale) {
  const double width = o.flat_object_width_mm / 1000.0, height = o.flat_object_height_mm / 1000.0;
  const Eigen::Vector3d half = box.size_m / 2;
  const double hx = half.x() - width / 2;
  const double top = -half.y() + height / 2;
  if (hx < 0 || unseen.core.empty()) return false;
  // The board's image at camera depth z less `reach` at each side, in the map's pixels.
  auto image_at = [&](double z, double reach) {
    return cv::Size(std::max(1, static_cast<int>((width * cam.f / z - 2 * reach) / scale)),
                    std::max(1, static_cast<int>((height * cam.fy / z - 2 * reach) / scale)));
  };
  // The board's smallest image (at the far end) finds the candidates; each is then checked with
  // the board's image where it would stand (sums over the unseen masks).
  const double far = (box.camera_from_volume * Eigen::Vector3d(0, 0, half.z())).z();
  const cv::Size least = image_at(far, unseen.reach_px);
  const cv::Size rim_least = image_at(far, unseen.rim_reach_px);
  std::vector<cv::Point> candidates;
  const cv::Mat& core = unseen.core;
  if (core.cols >= rim_least.width && core.rows >= rim_least.height) {
    cv::Mat eroded, rim_eroded;
    cv::erode(core, eroded, cv::getStructuringElement(cv::MORPH_RECT, least), cv::Point(-1, -1), 1,
              cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::erode(unseen.rim, rim_eroded, cv::getStructuringElement(cv::MORPH_RECT, rim_least),
              cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::findNonZero(eroded & rim_eroded, candidates);
  }
  cv::Mat sum, rim_sum;
  cv::integral(core / 255, sum, CV_32S);
  cv::integral(unseen.rim / 255, rim_sum, CV_32S);
  auto all_unseen = [&](const cv::Mat& s, cv::Point centre, cv::Size size) {
    const cv::Rect r =
        cv::Rect(centre.x - size.width / 2, centre.y - size.height / 2, size.width, size.height);
    if ((r & cv::Rect(0, 0, core.cols, core.rows)) != r) return false;
    const int total = s.at<int>(r.br()) - s.at<int>(r.y, r.br().x) - s.at<int>(r.br().y, r.x) +
                      s.at<int>(r.y, r.x);
    return total == r.area();
  };
  const int steps = static_cast<int>(std::ceil(box.size_m.z() / height));
  for (int i = 0; i <= steps; ++i) {
    const double t = std::min(-half.z() + i * height, half.z() - 1e-3);
    const double floor_margin = FloorMarginM(o, half, t, t);
    const double bottom = half.y() - floor_margin - height / 2;
    if (bottom >= top && !candidates.empty()) {
      std::array<Eigen::Vector2d, 4> quad;
      double deepest = 0;
      if (!CrossSectionImage(cam, box, hx, top, bottom, t, &quad, &deepest)) return true;
      for (Eigen::Vector2d& q : quad) {  // to the map's pixels
        q = Eigen::Vector2d((q.x() + 0.5) / scale - 0.5 - roi.x,
                            (q.y() + 0.5) / scale - 0.5 - roi.y);
      }
      const cv::Size size = image_at(deepest, unseen.reach_px);
      const cv::Size rim_size = image_at(deepest, unseen.rim_reach_px);
      for (const cv::Point& c : candidates) {
        if (InsideQuad(quad, Eigen::Vector2d(c.x, c.y), 1.0 / scale) && all_unseen(sum, c, size) &&
            all_unseen(rim_sum, c, rim_size) &&
            !(right && right->RulesOut(t,
                                       Eigen::Vector2d((roi.x + c.x + 0.5) * scale - 0.5,
                                                       (roi.y + c.y + 0.5) * scale - 0.5),
                                       Eigen::Vector2d(width, height)))) {
          return true;
        }
      }
    }
    if (height > floor_margin) {
      // On the floor: the part above the margin, its centre on a line across the box.
      const double part = height - floor_margin, centre_y = half.y() - floor_margin - part / 2;
      std::array<Eigen::Vector2d, 4> line;
      double deepest = 0;
      if (!CrossSectionImage(cam, box, hx, centre_y, centre_y, t, &line, &deepest)) return true;
      cv::Size size;
      Eigen::Vector2d centre;
      if (UnseenOnTheFloor(cam, box, unseen, right, roi, scale, hx, t, width, part, floor_margin,
                           deepest, &size, &centre)) {
        return true;
      }
    }
  }
  return false;
}

// The occlusion test: a run of unmeasured pixels is judged on the disparities of the first
// kOcclusionEndPx measured pixels beyond each of its ends, looked for within OcclusionReachPx of
// it at matching scale `scale`: the depth stage loses up to a block's half-width at each side of
// an edge, and the near surface's side face, which the left camera sees beside the strip, is
// often too dark or plain to measure.
constexpr int kOcclusionEndPx = 5;
int OcclusionReachPx(const VolumeOptions& o, int scale) {
  return static_cast<int>(std::ceil((4 * o.match_reach_px + kOcclusionEndPx) / scale));
}

// The box's image at one scale: its window (at that scale, with the disparities from the box's
// near end to behind its far end) and the full-size rows its matching reads; `error` for a box
// that asks too much of the depth stage.
struct ScaleWindow {
  int scale = 1;
  cv::Size size;
  SearchWindow window;
  cv::Range full_rows;
  std::string error;
};

ScaleWindow PlanWindow(const VolumeOptions& o, const Camera& cam, const Eigen::Vector2d& lo,
                       const Eigen::Vector2d& hi, double z_near, double z_far, cv::Size image,
                       int scale) {
  ScaleWindow w;
  w.scale = scale;
  w.size = cv::Size(image.width / scale, image.height / scale);
  w.window.roi_px =
      cv::Rect(cv::Point(static_cast<int>(std::floor(std::max(lo.x() / scale, -1.0))),
                         static_cast<int>(std::floor(std::max(lo.y() / scale, -1.0)))),
               cv::Point(static_cast<int>(std::ceil(std::min(hi.x() / scale, 1e5))) + 1,
                         static_cast<int>(std::ceil(std::min(hi.y() / scale, 1e5))) + 1)) &
      cv::Rect(0, 0, w.size.width, w.size.height);
  // The occlusion test judges a run of unmeasured pixels at the box's image's edge by the
  // surfaces just beyond it: the window reaches that far either side.
  if (o.occlusion_test && w.window.roi_px.area() > 0) {
    // The near surface lies right of the strip, the far one left of it: on the right by the
    // reach and the block's half-width (the depth stage measures no pixel nearer its window's
    // edge), on the left by a tile (the depth stage's tiles stay where they were).
    const int tile = o.disparity.tile_size_px;
    const int right = OcclusionReachPx(o, scale) + o.disparity.block_size_px / 2;
    const int left = std::min(tile, w.window.roi_px.x / tile * tile);
    const cv::Rect& r = w.window.roi_px;
    w.window.roi_px = cv::Rect(r.x - left, r.y, r.width + left + right, r.height) &
                      cv::Rect(0, 0, w.size.width, w.size.height);
  }
  w.window.min_depth_m = std::max(kMinBoxDepthM, z_near - o.foreground_reach_mm / 1000.0);
  w.window.max_depth_m = z_far + o.background_reach_mm / 1000.0;
  w.window.min_disparity_px = cam.fb / w.window.max_depth_m / scale;
  w.window.max_disparity_px = cam.fb / w.window.min_depth_m / scale;
  // The background's reach gives way to the range's limit (a box whose front is near: its own
  // disparities span much of it), down to the box's far end; only a box whose own disparities
  // exceed the limit asks too much.
  const double most_px = o.max_disparity_range_px / scale;
  if (w.window.max_disparity_px - w.window.min_disparity_px > most_px) {
    w.window.min_disparity_px =
        std::min(cam.fb / z_far / scale, w.window.max_disparity_px - most_px);
    w.window.max_depth_m = cam.fb / (w.window.min_disparity_px * scale);
  }
  const double range_px = (w.window.max_disparity_px - w.window.min_disparity_px) * scale;
  const cv::Rect roi = w.window.roi_px;
  if (roi.area() > o.max_window_px || range_px > o.max_disparity_range_px) {
    w.error = "the volume asks too much of the depth stage: its image is " +
              std::to_string(roi.area()) + " pixels at scale 1/" + std::to_string(scale) +
              " (at most " + std::to_string(o.max_window_px) + ") over " + Fixed(range_px, 1) +
              " px of disparity (at most " + Fixed(o.max_disparity_range_px, 1) + ")";
  }
  const cv::Range rows = RowsRead(o.disparity, roi, w.size.height);
  w.full_rows = roi.area() > 0 ? cv::Range(rows.start * scale, rows.end * scale) : cv::Range(0, 0);
  return w;
}

// The depth stage on the images reduced to the window's scale (its disparities in
// `disparity`), and the lines of sight followed.
bool Measure(const VolumeOptions& o, const Camera& cam, const VolumeBox& box,
             const cv::Mat& left_grey, const cv::Mat& right_grey, const ScaleWindow& w,
             SightMap* map, DisparityMap* disparity, std::string* error) {
  const int s = w.scale;
  cv::Mat left_small = left_grey, right_small = right_grey;
  if (s > 1) {
    left_small.create(w.size, CV_32F);
    right_small.create(w.size, CV_32F);
    const cv::Range rows(w.full_rows.start / s, w.full_rows.end / s);
    const cv::Rect fine(0, rows.start * s, w.size.width * s, rows.size() * s);
    const cv::Rect coarse(0, rows.start, w.size.width, rows.size());
    cv::resize(left_grey(fine), left_small(coarse), coarse.size(), 0, 0, cv::INTER_AREA);
    cv::resize(right_grey(fine), right_small(coarse), coarse.size(), 0, 0, cv::INTER_AREA);
  }
  if (!ComputeDisparity(o.disparity, left_small, right_small, w.window, disparity, error)) {
    return false;
  }
  *map = Follow(o, cam, box, *disparity, s);
  return true;
}

// The second looks' images: the frame reduced twice (its window's rows filled), the sight map's
// window at that size and, per pixel of it, where its line of sight enters and leaves the box
// (disparity at that size; NaN where the line misses the box).
struct HalfView {
  static constexpr int kReduce = 2;
  cv::Mat left, right;
  cv::Range rows;
  cv::Rect roi;
  cv::Mat enter_px, leave_px;
  cv::Mat unmeasured;  // CV_8U, roi's size: the map's unmeasured pixels there
  NoiseModel noise;    // of `left` over roi
  // A map pixel's pixel in roi.
  cv::Point Of(const SightMap& map, int x, int y) const {
    const int s = map.scale;
    return cv::Point(((map.roi.x + x) * s + s / 2) / kReduce - roi.x,
                     ((map.roi.y + y) * s + s / 2) / kReduce - roi.y);
  }
  bool Holds(const cv::Point& q) const { return q.inside(cv::Rect(0, 0, roi.width, roi.height)); }
};

// The half view's pixels (CV_8U, its roi's size, 255) of the map's pixels set in `of_map`
// (CV_8U, the map's size).
cv::Mat HalfMask(const HalfView& v, const SightMap& map, const cv::Mat& of_map) {
  cv::Mat mask(v.roi.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < map.sight.rows; ++y) {
    const uint8_t* want = of_map.ptr<uint8_t>(y);
    for (int x = 0; x < map.sight.cols; ++x) {
      const cv::Point q = v.Of(map, x, y);
      if (want[x] && v.Holds(q)) mask.at<uint8_t>(q) = 255;
    }
  }
  return mask;
}

void FollowLines(const Camera& cam, const VolumeBox& box, const cv::Mat& mask, HalfView* view);

// The half view; empty (roi.area() == 0) when the window has no rows there. The lines of sight
// are followed for the map's unmeasured pixels only.
HalfView ReduceTwice(const Camera& cam, const VolumeBox& box, const cv::Mat& left_grey,
                     const cv::Mat& right_grey, const ScaleWindow& w, const SightMap& map) {
  constexpr int kReduce = HalfView::kReduce;
  HalfView v;
  const int s = map.scale;
  const cv::Size half(left_grey.cols / kReduce, left_grey.rows / kReduce);
  v.rows = cv::Range(w.full_rows.start / kReduce, w.full_rows.end / kReduce);
  if (v.rows.size() <= 0) return v;
  v.left.create(half, CV_32F);
  v.right.create(half, CV_32F);
  const cv::Rect fine(0, v.rows.start * kReduce, half.width * kReduce, v.rows.size() * kReduce);
  const cv::Rect coarse(0, v.rows.start, half.width, v.rows.size());
  cv::resize(left_grey(fine), v.left(coarse), coarse.size(), 0, 0, cv::INTER_AREA);
  cv::resize(right_grey(fine), v.right(coarse), coarse.size(), 0, 0, cv::INTER_AREA);
  const cv::Rect full(map.roi.x * s, map.roi.y * s, map.roi.width * s, map.roi.height * s);
  v.roi = cv::Rect(cv::Point(full.x / kReduce, full.y / kReduce),
                   cv::Point((full.br().x + kReduce - 1) / kReduce,
                             (full.br().y + kReduce - 1) / kReduce)) &
          cv::Rect(0, v.rows.start, half.width, v.rows.size());
  if (v.roi.area() == 0) return v;
  // (Only the unmeasured pixels are looked at again.)
  v.unmeasured = HalfMask(v, map, map.sight == Sight::kUnmeasured);
  v.noise = EstimateNoise(v.left(v.roi));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  v.enter_px = cv::Mat(v.roi.size(), CV_32F, cv::Scalar(nan));
  v.leave_px = cv::Mat(v.roi.size(), CV_32F, cv::Scalar(nan));
  FollowLines(cam, box, v.unmeasured, &v);
  return v;
}

// Where the lines of sight of the half view's pixels set in `mask` enter and leave the box
// (HalfView::enter_px, leave_px).
void FollowLines(const Camera& cam, const VolumeBox& box, const cv::Mat& mask, HalfView* view) {
  constexpr int kReduce = HalfView::kReduce;
  HalfView& v = *view;
  const Eigen::Matrix3d box_from_camera = box.camera_from_volume.linear().transpose();
  const Eigen::Vector3d origin = -(box_from_camera * box.camera_from_volume.translation());
  for (int y = 0; y < v.roi.height; ++y) {
    for (int x = 0; x < v.roi.width; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const double u = (v.roi.x + x + 0.5) * kReduce - 0.5,
                   vv = (v.roi.y + y + 0.5) * kReduce - 0.5;
      const Passage p = Through(origin, box_from_camera * cam.Ray(u, vv), box.size_m / 2);
      if (p.hits && p.leave > 0) {
        v.leave_px.at<float>(y, x) = static_cast<float>(cam.fb / p.leave / kReduce);
        v.enter_px.at<float>(y, x) =
            static_cast<float>(cam.fb / std::max(p.enter, kMinBoxDepthM) / kReduce);
      }
    }
  }
}

// The unmeasured map pixels whose pixel in the half view is set in `half_mask` become seen.
void SeeWhere(const HalfView& v, const cv::Mat& half_mask, SightMap* map) {
  for (int y = 0; y < map->sight.rows; ++y) {
    uint8_t* sight = map->sight.ptr<uint8_t>(y);
    for (int x = 0; x < map->sight.cols; ++x) {
      const cv::Point q = v.Of(*map, x, y);
      if (sight[x] == Sight::kUnmeasured && v.Holds(q) && half_mask.at<uint8_t>(q)) {
        sight[x] = Sight::kSeen;
      }
    }
  }
}

// The second look (VolumeOptions::behind_test): the unmeasured lines of sight whose surface is
// clearly behind the box, on the images reduced twice, become seen.
// Which of the half view's pixels set in `test` see a surface clearly behind the box
// (ClearlyBehind with the second look's criteria and a block of `block_px` there), the window's
// disparities at matching scale `scale` searched.
cv::Mat ClearlyBehindOnHalf(const VolumeOptions& o, int block_px, const HalfView& v,
                            const ScaleWindow& w, int scale, const cv::Mat& test) {
  constexpr int kReduce = HalfView::kReduce;
  volume_internal::BehindTest t;
  t.block_px = block_px;
  t.margin_px = o.behind_margin_px / kReduce;
  t.cost_ratio = o.behind_cost_ratio;
  t.min_gradient_grey = o.behind_min_gradient_grey;
  t.min_texture_noise = o.behind_min_texture_noise;
  t.min_separation_noise = o.behind_min_separation_noise;
  t.noise = v.noise;
  const int min_d = static_cast<int>(std::floor(w.window.min_disparity_px * scale / kReduce)) - 1;
  const int max_d = static_cast<int>(std::ceil(w.window.max_disparity_px * scale / kReduce)) + 1;
  return volume_internal::ClearlyBehind(t, v.left, v.right, v.rows, v.roi, v.leave_px, test, min_d,
                                        max_d);
}

void LookBehind(const VolumeOptions& o, const HalfView& v, const ScaleWindow& w, SightMap* map) {
  SeeWhere(v, ClearlyBehindOnHalf(o, o.behind_block_px, v, w, map->scale, v.unmeasured), map);
}

// The rim check (VolumeOptions::rim_check): `unseen` (the map's hidden or unmeasured pixels)
// grown by the seen pixels within match_reach_px - rim_reach_px of it that a block of
// rim_block_px on the half view does not see through (ClearlyBehind): Unseen::rim.
cv::Mat LookAtTheRims(const VolumeOptions& o, const Camera& cam, const VolumeBox& box, HalfView* v,
                      const ScaleWindow& w, const SightMap& map, const cv::Mat& unseen) {
  const int s = map.scale;
  const int reach = static_cast<int>(std::ceil((o.match_reach_px - o.rim_reach_px) / s));
  if (reach <= 0) return unseen.clone();
  cv::Mat near_unseen;
  cv::dilate(unseen, near_unseen,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * reach + 1, 2 * reach + 1)));
  const cv::Mat rim = near_unseen & (map.sight == Sight::kSeen);
  if (cv::countNonZero(rim) == 0) return unseen.clone();
  const cv::Mat rim_half = HalfMask(*v, map, rim);
  FollowLines(cam, box, rim_half, v);
  const cv::Mat sure = ClearlyBehindOnHalf(o, o.rim_block_px, *v, w, s, rim_half);
  cv::Mat could_hide = unseen.clone();
  for (int y = 0; y < rim.rows; ++y) {
    const uint8_t* in_rim = rim.ptr<uint8_t>(y);
    uint8_t* out = could_hide.ptr<uint8_t>(y);
    for (int x = 0; x < rim.cols; ++x) {
      const cv::Point q = v->Of(map, x, y);
      if (in_rim[x] && !(v->Holds(q) && sure.at<uint8_t>(q))) out[x] = 255;
    }
  }
  return could_hide;
}

// The median of the first `count` valid disparities of a row's pixels from `from` on in `step`
// (+1 or -1), within `reach` pixels, whose sight is in `sights` (a bit per Sight); NaN with fewer
// than count / 2 + 1 of them.
float RunEndDisparity(const float* d, const uint8_t* valid, const uint8_t* sight, int cols,
                      int from, int step, int count, int reach, unsigned sights) {
  float values[8];
  int n = 0;
  for (int i = 0, x = from; i < reach && n < count && n < 8 && x >= 0 && x < cols; ++i, x += step) {
    if (valid[x] && d[x] > 0 && ((sights >> sight[x]) & 1u)) values[n++] = d[x];
  }
  if (n < count / 2 + 1) return std::numeric_limits<float>::quiet_NaN();
  std::nth_element(values, values + n / 2, values + n);
  return values[n / 2];
}

// The occlusion test (VolumeOptions::occlusion_test): a run of unmeasured pixels along a row,
// between a surface measured on its left and a nearer one on its right, no wider than
// the difference of their disparities (plus occlusion_tolerance_px), is where the left camera
// sees the far surface and the right camera the near one's side: no match there is the
// geometry's, not something unseen. Its pixels become seen where their block shows texture and
// matches nowhere inside the box (a textured object in the box would be seen by both cameras:
// nothing beside the box hides a point in it from a camera in front of it).
void SeeOcclusions(const VolumeOptions& o, const HalfView& v, const DisparityMap& disparity,
                   SightMap* map) {
  constexpr int kReduce = HalfView::kReduce;
  const int s = map->scale;
  constexpr int kEnd = kOcclusionEndPx;
  const int reach = OcclusionReachPx(o, s);
  // The far surface: seen through the box or beside its image; the near one: anything measured.
  const unsigned far_sights = (1u << Sight::kSeen) | (1u << Sight::kOutside);
  const unsigned near_sights = far_sights | (1u << Sight::kInside) | (1u << Sight::kHidden);
  const float tolerance = static_cast<float>(o.occlusion_tolerance_px / s);
  cv::Mat explained(map->sight.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < map->sight.rows; ++y) {
    const uint8_t* sight = map->sight.ptr<uint8_t>(y);
    const float* d = disparity.disparity_px.ptr<float>(y);
    const uint8_t* valid = disparity.valid.ptr<uint8_t>(y);
    uint8_t* out = explained.ptr<uint8_t>(y);
    const int cols = map->sight.cols;
    for (int x = 0; x < cols;) {
      if (sight[x] != Sight::kUnmeasured) {
        ++x;
        continue;
      }
      const int a = x;
      while (x < cols && sight[x] == Sight::kUnmeasured) ++x;
      const int b = x;
      const float far = RunEndDisparity(d, valid, sight, cols, a - 1, -1, kEnd, reach, far_sights);
      const float near = RunEndDisparity(d, valid, sight, cols, b, 1, kEnd, reach, near_sights);
      if (std::isfinite(far) && std::isfinite(near) && near - far >= 1.0f &&
          static_cast<float>(b - a) <= near - far + tolerance) {
        std::fill(out + a, out + b, uint8_t{255});
      }
    }
  }
  if (cv::countNonZero(explained) == 0) return;
  volume_internal::InsideMatchTest t;
  t.block_px = o.occlusion_block_px;
  t.margin_px = o.behind_margin_px / kReduce;
  t.max_zncc = o.occlusion_max_zncc;
  t.min_spread_grey = o.behind_min_gradient_grey;
  t.min_texture_noise = o.occlusion_min_texture_noise;
  t.noise = v.noise;
  SeeWhere(v,
           volume_internal::NoMatchInside(t, v.left, v.right, v.rows, v.roi, v.enter_px, v.leave_px,
                                          HalfMask(v, *map, explained)),
           map);
}

// The verdict on a box whose lines of sight were followed (`r` has its shares and objects).
void Judge(const VolumeOptions& o, VolumeResult* r) {
  std::ostringstream m;
  if (!r->objects.empty()) {
    const VolumeObject& big = r->objects.front();
    r->status = VolumeStatus::kOccupied;
    m << big.kind << " of " << Fixed(big.size_mm.x(), 0) << " x " << Fixed(big.size_mm.y(), 0)
      << " x " << Fixed(big.size_mm.z(), 0) << " mm (width x height x depth, as measured) at "
      << Fixed(big.center_m.x() * 1000, 0) << ", " << Fixed(big.center_m.y() * 1000, 0) << ", "
      << Fixed(big.center_m.z() * 1000, 0) << " mm (camera frame)";
    if (r->objects.size() > 1) m << " and " << r->objects.size() - 1 << " more";
    r->message = m.str();
    return;
  }
  const double measured = r->seen_share;
  r->status = VolumeStatus::kCannotTell;
  if (r->in_view_share < o.min_in_view_share) {
    m << "only " << Fixed(r->in_view_share * 100, 1)
      << "% of the volume is in the camera's view (at least " << Fixed(o.min_in_view_share * 100, 1)
      << "%)";
  } else if (measured < o.min_measured_share) {
    m << "the depth stage measured only " << Fixed(measured * 100, 1)
      << "% of the volume's image (at least " << Fixed(o.min_measured_share * 100, 1) << "%; "
      << Fixed(r->hidden_share * 100, 1) << "% hidden by something in front of it, "
      << Fixed(r->unmeasured_share * 100, 1) << "% without a match: a surface without "
      << "texture, too dark, or beyond the depth stage's reach behind it)";
  } else if (r->hiding_place_found) {
    m << "a patch of the volume's image was not seen (hidden or without a match) where a "
      << Fixed(o.smallest_object_mm, 0) << " mm object " << Fixed(r->hiding_place_depth_mm, 0)
      << " mm into the volume would be " << r->smallest_object_image_px << " px across (less "
      << Fixed(o.match_reach_px, 0) << " px at each side that a block can fill from behind it";
    if (o.rim_check) {
      m << ", and less " << Fixed(o.rim_reach_px, 0)
        << " px where a small block did not see through its rim";
    }
    m << "); the largest unseen patch is " << r->largest_unseen_square_px << " px";
  } else if (r->unseen_flat_strip) {
    m << "a strip of the volume's image was not seen (hidden or without a match) where a "
      << Fixed(o.flat_object_width_mm, 0) << " x " << Fixed(o.flat_object_height_mm, 0)
      << " mm board could lie flat in it, above its floor (" << r->flat_object_image_px.width
      << " x " << r->flat_object_image_px.height << " px at its far end, less "
      << Fixed(o.match_reach_px, 0) << " px at each side)";
  } else {
    r->status = VolumeStatus::kFree;
    m << "nothing in the volume; " << Fixed(measured * 100, 1) << "% of its image seen through, "
      << Fixed(r->in_view_share * 100, 1) << "% of it in view";
  }
  r->message = m.str();
}

// A box too little of whose image was measured: when the image is dim (mean grey below half
// of target_mean_grey) or saturated, the camera hint and its advice in the message.
// How far the exposure may rise before more than the beam's max_saturated_share of its window
// reaches saturated_grey: the box stands on the beam found at this exposure, and a hint metered
// on the box's image alone can turn a bright beam's face white in the frame taken at it (held out,
// the beam was then lost: docs/RESULTS.md). Infinite without the beam's window.
// `depth`: the input's OpenCV depth (its full scale).
double BeamHeadroom(const BeamOptions& o, const BeamResult& beam, int depth) {
  const cv::Mat& roi = beam.left_rectified_roi;
  if (roi.empty()) return std::numeric_limits<double>::infinity();
  double lo = 0, hi = 0;
  cv::minMaxLoc(roi, &lo, &hi);
  const double to_eight_bit = 255.0 / FullScale(depth, hi, o.stereo.input_full_scale_grey);
  std::vector<float> grey(roi.begin<float>(), roi.end<float>());
  const size_t k =
      std::min(grey.size() - 1,
               static_cast<size_t>(std::floor((1.0 - o.max_saturated_share) * grey.size())));
  std::nth_element(grey.begin(), grey.begin() + static_cast<std::ptrdiff_t>(k), grey.end());
  return o.saturated_grey / std::max(grey[k] * to_eight_bit, 1.0);
}

// A dim image's factor is at most the headroom of the beam the box stands on (`beam`: null for a
// box given in the camera frame; `depth`: the input's OpenCV depth).
void HintExposure(const VolumeOptions& o, const BeamResult* beam, int depth, VolumeResult* r) {
  CameraHint& hint = r->camera_hint;
  if (hint.exposure_region_px.area() == 0) return;
  const bool bright = hint.saturated_share > o.max_saturated_share;
  if (!bright && !(hint.mean_grey < o.target_mean_grey / 2)) return;
  const char* kRegion = "the volume's image";
  AimExposure(o.target_mean_grey, bright, kRegion, &hint);
  if (!bright && beam) {
    CapExposure(BeamHeadroom(o.beam, *beam, depth), kRegion,
                "more would saturate the beam's face, which the volume stands on", &hint);
  }
  std::ostringstream m;
  m << "; its image is " << (bright ? "saturated" : "dim") << " (mean grey "
    << Fixed(hint.mean_grey, 1) << ", " << Fixed(hint.saturated_share * 100, 1)
    << "% saturated): " << hint.advice;
  r->message += m.str();
}

// The beam's options for the check: it needs the beam alone, not the uprights beside the slot.
BeamOptions WithoutUprights(BeamOptions o) {
  o.find_uprights = false;
  return o;
}

}  // namespace

VolumeChecker::VolumeChecker(const StereoRig& rig, const VolumeOptions& options)
    : options_(options),
      beam_(rig, WithoutUprights(options.beam)),
      stereo_(rig, options.beam.stereo) {
  options_.Check();
}

VolumeBox VolumeChecker::BoxOnBeam(const Pose& camera_from_beam,
                                   const Eigen::Vector3d& size_m) const {
  const VolumeOptions& o = options_;
  // Beam frame: x along the edge, y down, z into the rack; the edge at the origin.
  const Eigen::Vector3d centre(o.lateral_offset_mm / 1000.0,
                               -(o.floor_clearance_mm / 1000.0 + size_m.y() / 2),
                               size_m.z() / 2 - o.front_overhang_mm / 1000.0);
  VolumeBox box;
  box.camera_from_volume = camera_from_beam * Eigen::Translation3d(centre);
  box.size_m = size_m;
  return box;
}

VolumeResult VolumeChecker::CheckOnBeam(const cv::Mat& left, const cv::Mat& right,
                                        const Eigen::Vector3d& size_m,
                                        const Eigen::Vector3d& expected_edge_m) const {
  VolumeResult result;
  result.on_beam = true;
  if (!size_m.allFinite() || !(size_m.minCoeff() > 0) || !(size_m.maxCoeff() <= kMaxBoxSideM)) {
    result.message = "the volume's width, height and depth must be > 0 and at most 20000 mm";
    return result;
  }
  BeamResult beam = beam_.Locate(left, right, expected_edge_m);
  if (beam.status == Status::kBadInput) {
    result.message = beam.message;
    result.beam = std::move(beam);
    return result;
  }
  // Without the beam the box cannot be placed well enough to call it free; placed at the
  // expected edge (camera axes) it can still show what stands there (a pallet or a load on the
  // beam hides the beam's edge).
  const bool found = beam.status == Status::kFound;
  const Pose camera_from_beam =
      found ? beam.camera_from_beam : Pose(Eigen::Translation3d(expected_edge_m));
  result = CheckBox(left, right, BoxOnBeam(camera_from_beam, size_m), found ? &beam : nullptr);
  result.on_beam = true;
  StageTimings timings = beam.timings;
  for (const auto& stage : result.timings.stages_ms) timings.Add(stage.first, stage.second);
  result.timings = timings;
  if (!found && result.status == VolumeStatus::kOccupied) {
    result.message +=
        "; the volume was placed at the expected beam edge, the beam not being "
        "found (" +
        beam.message + ")";
  } else if (!found && result.status != VolumeStatus::kBadInput) {
    result.status = VolumeStatus::kCannotTell;
    result.message = "the volume cannot be placed on the beam: " + beam.message;
    if (beam.camera_hint.present && !result.camera_hint.present) {
      result.camera_hint = beam.camera_hint;
    }
  }
  result.beam = std::move(beam);
  return result;
}

VolumeResult VolumeChecker::Check(const cv::Mat& left, const cv::Mat& right,
                                  const VolumeBox& box) const {
  return CheckBox(left, right, box, nullptr);
}

VolumeResult VolumeChecker::CheckBox(const cv::Mat& left, const cv::Mat& right,
                                     const VolumeBox& box, const BeamResult* beam) const {
  const VolumeOptions& o = options_;
  VolumeResult result;
  result.box = box;
  const Camera cam(stereo_.rectification());
  // The box itself.
  const std::array<Eigen::Vector3d, 8> corners = Corners(box);
  double z_near = std::numeric_limits<double>::infinity(), z_far = 0;
  bool finite = box.size_m.allFinite() && box.camera_from_volume.matrix().allFinite();
  for (const Eigen::Vector3d& c : corners) {
    z_near = std::min(z_near, c.z());
    z_far = std::max(z_far, c.z());
  }
  if (!finite || !(box.size_m.minCoeff() > 0) || !(box.size_m.maxCoeff() <= kMaxBoxSideM) ||
      !(z_near >= kMinBoxDepthM)) {
    result.message =
        "the volume must be finite, its sides > 0 and at most 20000 mm, and all of it at least "
        "100 mm in front of the camera";
    return result;
  }
  // The frame (its checks first: a frame of the wrong size is bad input).
  std::string error;
  cv::Mat left_grey, right_grey;
  if (!stereo_.Rectify(left, right, cv::Range(0, 0), &left_grey, &right_grey, &error)) {
    result.message = error;
    return result;
  }
  const cv::Size image = left.size();
  auto start = SteadyClock::now();
  result.in_view_share = InViewShare(cam, box, image);
  // The box's image (the corners' bounding box, in the image) and its disparities.
  Eigen::Vector2d lo = cam.Project(corners[0]), hi = lo;
  for (const Eigen::Vector3d& c : corners) {
    lo = lo.cwiseMin(cam.Project(c));
    hi = hi.cwiseMax(cam.Project(c));
  }
  const int s = o.matching_scale;
  const ScaleWindow w = PlanWindow(o, cam, lo, hi, z_near, z_far, image, s);
  if (!w.error.empty()) {
    result.message = w.error;
    return result;
  }
  const cv::Rect roi = w.window.roi_px;
  result.scale = s;
  result.window_px = cv::Rect(roi.x * s, roi.y * s, roi.width * s, roi.height * s);
  if (roi.area() == 0 || result.in_view_share == 0) {
    result.status = VolumeStatus::kCannotTell;
    result.message = "the volume is not in the camera's view";
    return result;
  }
  if (!stereo_.Rectify(left, right, w.full_rows, &left_grey, &right_grey, &error)) {
    result.message = error;
    return result;
  }
  result.timings.Add("volume_rectify", MsSince(start));
  start = SteadyClock::now();
  SightMap map;
  DisparityMap disparity;
  // The image's exposure, over the window (its rows were rectified).
  CameraHint& hint = result.camera_hint;
  hint.exposure_region_px =
      result.window_px & cv::Rect(0, w.full_rows.start, image.width, w.full_rows.size());
  if (hint.exposure_region_px.area() > 0) {
    // On the 8-bit scale of the sensor's full scale (a 16-bit frame's levels are not 8-bit's):
    // FullScale of the brightest level of the rows rectified, whole rows (more likely to hold a
    // level near the top than the window).
    const cv::Mat region = left_grey(hint.exposure_region_px);
    double lo = 0, hi = 0;
    cv::minMaxLoc(left_grey.rowRange(w.full_rows), &lo, &hi);
    const double full_scale = FullScale(left.depth(), hi, o.beam.stereo.input_full_scale_grey);
    hint.mean_grey = cv::mean(region)[0] * 255.0 / full_scale;
    hint.saturated_share = static_cast<double>(cv::countNonZero(
                               region >= o.saturation_share_of_full_scale * full_scale)) /
                           region.total();
  }
  if (!Measure(o, cam, box, left_grey, right_grey, w, &map, &disparity, &error)) {
    result.status = VolumeStatus::kCannotTell;
    result.message = "the depth stage could not measure the volume's image (" + error + ")";
    HintExposure(o, beam, left.depth(), &result);
    return result;
  }
  result.timings.Add("volume_match", MsSince(start));
  start = SteadyClock::now();
  result.objects = Objects(o, box, &map);
  HalfView half;
  if (o.behind_test || o.occlusion_test || o.rim_check) {
    half = ReduceTwice(cam, box, left_grey, right_grey, w, map);
    if (half.roi.area() > 0) {
      if (o.behind_test) LookBehind(o, half, w, &map);
      if (o.occlusion_test) SeeOcclusions(o, half, disparity, &map);
    }
    result.timings.Add("volume_behind", MsSince(start));
    start = SteadyClock::now();
  }
  std::array<int, 5> count{};
  for (int y = 0; y < map.sight.rows; ++y) {
    const uint8_t* sight = map.sight.ptr<uint8_t>(y);
    for (int x = 0; x < map.sight.cols; ++x) ++count[std::min<int>(sight[x], 4)];
  }
  const int in_image = map.sight.rows * map.sight.cols - count[Sight::kOutside];
  result.image_pixels = in_image * s * s;
  auto share = [&](Sight what) {
    return in_image ? count[what] / static_cast<double>(in_image) : 0.0;
  };
  result.seen_share = share(Sight::kSeen);
  result.occupied_share = share(Sight::kInside);
  result.hidden_share = share(Sight::kHidden);
  result.unmeasured_share = share(Sight::kUnmeasured);
  // Where an object without texture could stand unseen.
  Unseen unseen;
  unseen.core = (map.sight == Sight::kHidden) | (map.sight == Sight::kUnmeasured);
  unseen.reach_px = o.match_reach_px;
  unseen.rim = unseen.core;
  unseen.rim_reach_px = o.match_reach_px;
  if (o.rim_check && half.roi.area() > 0) {
    unseen.rim = LookAtTheRims(o, cam, box, &half, w, map, unseen.core);
    unseen.rim_reach_px = o.rim_reach_px;
    result.timings.Add("volume_rims", MsSince(start));
    start = SteadyClock::now();
  }
  const cv::Mat distance = UnseenDistance(unseen.core);
  result.largest_unseen_square_px = LargestUnseenSquare(distance, s);
  std::optional<RightView> right_image;
  if (o.right_view_check) {
    right_image.emplace(cam, box, disparity, s, o.match_reach_px, o.right_view_behind_px);
  }
  volume_internal::PhotoTest photo = volume_internal::PhotoTestFor(o);
  if (right_image && o.photo_check) {
    photo.left = left_grey;
    photo.right = right_grey;
    photo.rows = w.full_rows;
    photo.min_disparity_px = w.window.min_disparity_px * s;
    photo.max_disparity_px = w.window.max_disparity_px * s;
    right_image->SetPhotoTest(&photo);
  }
  const RightView* right_view = right_image ? &*right_image : nullptr;
  FindHidingPlace(o, cam, box, unseen, right_view, distance, map.roi, s, &result);
  result.flat_object_image_px =
      cv::Size(static_cast<int>(std::floor(o.flat_object_width_mm / 1000.0 * cam.f / z_far)),
               static_cast<int>(std::floor(o.flat_object_height_mm / 1000.0 * cam.fy / z_far)));
  result.unseen_flat_strip = BoardCouldHide(o, cam, box, unseen, right_view, map.roi, s);
  result.sight = map.sight;
  result.timings.Add("volume_judge", MsSince(start));

  Judge(o, &result);
  if (result.status == VolumeStatus::kCannotTell && result.in_view_share >= o.min_in_view_share &&
      result.seen_share < o.min_measured_share) {
    HintExposure(o, beam, left.depth(), &result);
  }
  return result;
}

}  // namespace pallet
