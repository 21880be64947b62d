#pragma once

// The free-volume check, for a truck that puts a pallet down (issue 18): is a box of the slot
// free of anything, from one stereo frame? The box stands on the rack's front beam (found by
// BeamLocator) or is given in the camera frame.
//
// How: the depth stage measures the box's whole image (at a reduced scale) over the disparities
// from the box's front to well behind it. Each pixel of the box's image is then one line of sight
// through the box: it sees through it (its surface lies behind the box, or on the box's faces),
// into it (the surface lies inside: something occupies the box), not into it (the surface lies in
// front of the box and hides it) or nothing (unmeasured). Pixels that see into the box are grouped
// into objects; the box is free only where no object is found AND the lines of sight cover it:
// nearly all of it in view, nearly all its image measured, and no hidden or unmeasured patch large
// enough to hide the smallest object that must be found.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/camera_hint.h"
#include "pallet/core/pose.h"
#include "pallet/core/status.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/rack/beam.h"
#include "pallet/stereo/disparity.h"

namespace pallet {

enum class VolumeStatus {
  kFree,        // the box was seen and nothing is in it
  kOccupied,    // something is in it (VolumeResult::objects)
  kCannotTell,  // too little of the box was seen or measured (message says why); never "free"
  kBadInput,    // the input cannot be used
};
// "free", "occupied", "cannot_tell", "bad_input".
const char* ToString(VolumeStatus status);

// The box: its centre and axes in the camera frame (camera_from_volume; for a box on the beam,
// x along the beam, y down, z into the rack), and its size along those axes, metres.
struct VolumeBox {
  Pose camera_from_volume = Pose::Identity();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
};

// The depth stage's options for the volume check: the pallet face's (DisparityOptions) with a
// block of 15 px (backgrounds are dim and far): on 40 random empty slots the median share of the
// volume's image seen through rose from 0.66 (9 px) to 0.69. Without the speckle filter or with a
// lower ZNCC it measured more again, but found "objects" of a few millimetres in front of a flat
// back wall (docs/RESULTS.md).
DisparityOptions VolumeDisparityOptions();

struct VolumeOptions {
  // The beam, for a box standing on it.
  BeamOptions beam;
  // A box standing on the beam: its front face this far in front of the beam's top front edge
  // (a pallet put down overhangs the beam's face: SPEC's slot has it 50 mm), its bottom this far
  // above the beam's top, its centre this far along the beam from the beam frame's origin.
  double front_overhang_mm = 50.0;
  double floor_clearance_mm = 0.0;
  double lateral_offset_mm = 0.0;

  // The depth stage runs on the images reduced by this factor (1, 2 or 4). Reduced images match
  // faster but lose the fine texture of far surfaces (a concrete wall 2.5 m away behind the slot
  // measured 82% at 1 and 65% at 2: docs/RESULTS.md).
  int matching_scale = 1;
  DisparityOptions disparity = VolumeDisparityOptions();
  // The disparities searched reach this far behind the box's far end (the surfaces a line of
  // sight through the box lands on: a wall, the floor, the next pallet) and this far in front of
  // its near end. A surface further away is not measured: the reach is a warehouse's depth, not
  // the slot's (with 2000 mm the wall behind the rack's next row, 2.05-2.45 m behind the suite's
  // volumes, was never measured and its slots could not be free: docs/RESULTS.md); it costs a
  // few disparities (the far ones are small). Where the disparities from the box's front to
  // there would span more than max_disparity_range_px, the reach is shortened to fit (down to
  // the box's far end).
  double background_reach_mm = 10000.0;
  double foreground_reach_mm = 100.0;
  // The most work a check may ask for: the matched window's pixels (at matching_scale) and the
  // width of its disparity range (at full size).
  int max_window_px = 1200000;
  double max_disparity_range_px = 160.0;

  // A measured point is in the box when it lies at least inside_margin_mm inside each of the
  // box's faces, and along its line of sight at least inside_margin_mm plus depth_margin_px of
  // disparity (the depth stage's error, at full size) from where the line enters and leaves the
  // box. A point nearer than the entry by that much hides the box.
  double inside_margin_mm = 10.0;
  double depth_margin_px = 0.3;
  // Above the box's floor (a box on the beam: the beam's top) the margin is floor_margin_mm:
  // the beam's top is seen edge-on and its matches scatter in depth, which moves them up and
  // down, and the beam's height is known to a few millimetres (a flat thing lower than this on
  // the beam, such as a board lying flat, is found only where it rises above it).
  double floor_margin_mm = 20.0;
  // The beams' tops are at the box's ends: the front beam's from its front to front_overhang_mm
  // plus the beam's depth (50 mm) behind it, the rear beam's likewise at the far end. So the
  // floor's margin holds only within floor_margin_depth_mm of the box's front and far ends (the
  // overhang, the beam and its scatter); between them the box's floor is air over the slot, and
  // what is measured there above inside_margin_mm is in the box (with the margin everywhere, a
  // board 22 mm high lying across the slot there passed for the floor: docs/RESULTS.md).
  double floor_margin_depth_mm = 150.0;
  // Pixels in the box (8-connected, at matching_scale) form an object when they are at least
  // min_object_area_px (at full size) together; fewer are the depth stage's outliers.
  double min_object_area_px = 60.0;
  // An object whose every extent is below this is "something small" in the result.
  double small_object_mm = 200.0;

  // The lines of sight the depth stage left unmeasured get a second look, on the images reduced
  // twice: a pixel whose block (behind_block_px, at that size) of grey-level gradients matches
  // better, by behind_cost_ratio, at some disparity beyond where its line of sight leaves the
  // box (by behind_margin_px, full size) than at any disparity from there to the front, is seen
  // through: the surface it sees is behind the box, wherever exactly (the depth stage keeps
  // only unique sub-pixel matches, which a dim or fine-textured wall far behind rarely gives).
  // Its block must show texture: a mean gradient of at least behind_min_gradient_grey (8-bit)
  // and behind_min_texture_noise times the image noise's sigma there (estimated on the image,
  // as the depth stage does); and the best match in front must be worse than the best behind by
  // at least behind_min_separation_noise times sigma sqrt(block pixels), what noise alone could
  // give: a faint surface in the box must not pass for one behind it.
  bool behind_test = true;
  int behind_block_px = 7;
  double behind_cost_ratio = 0.8;
  double behind_margin_px = 1.0;
  double behind_min_gradient_grey = 1.0;
  double behind_min_texture_noise = 3.0;
  double behind_min_separation_noise = 3.0;

  // The runs of unmeasured pixels along a row that lie between a surface measured on their left
  // and a nearer one on their right, and are no wider than the difference of their disparities
  // plus occlusion_tolerance_px (full size; the depth stage loses up to a block's half-width at
  // each end), are where the left camera sees the far surface past the near one's edge and the
  // right camera sees the near one (a neighbour's pallet beside the slot hides a strip of the
  // wall from the right camera, some 40 px wide on the long side). Such a pixel becomes seen
  // when, on the images reduced twice, its block of occlusion_block_px (whose half-width there
  // is at most match_reach_px) shows texture (a grey-level spread of at least
  // occlusion_min_texture_noise times the noise's sigma and behind_min_gradient_grey) and
  // matches nowhere inside the box: normalised cross-correlation below occlusion_max_zncc at
  // every whole and half disparity from where its line of sight leaves the box to where it
  // enters it (with behind_margin_px). A textured object in the box would match: nothing beside
  // the box hides a point of it from either camera, and a block of spread 2 sigma matches its
  // own image with a correlation of about 1 - 1 / 2^2 = 0.75, where two unrelated blocks of 49
  // pixels rarely reach 0.5. An object without texture matches itself away from its edges (a
  // flat block fails the texture test), so its image less the reach stays unseen.
  // (It was off while floor_margin_mm held over the whole floor: on the held-out slots of
  // tests/bench/volume_table it then turned 2 of 204 occupied slots free, each a board 22 mm high
  // lying on the box's floor, of which only 2 mm rose above the margin; with the margin kept to
  // the beams and a face pitched beyond max_face_pitch_offset_deg refused as the beam's, none of
  // 204 held out nor 209 on the suite: docs/RESULTS.md.)
  bool occlusion_test = true;
  double occlusion_tolerance_px = 16.0;
  int occlusion_block_px = 7;
  double occlusion_max_zncc = 0.6;
  double occlusion_min_texture_noise = 2.0;

  // Free only where: at least min_in_view_share of the box lies in the camera's view (sampled on
  // a grid), at least min_measured_share of the box's image (in view) was measured, no place in
  // the box lets a cube of smallest_object_mm stand with the image of its front face unmeasured
  // or hidden (resting on the box's floor: of its part above the floor's margin there, below
  // which a measured point passes for the floor), and no place lets a board lying flat,
  // flat_object_width_mm wide and flat_object_height_mm high, lie with its front face's image
  // unseen (a flat board without texture shows only as a strip the depth stage cannot measure;
  // on the floor, only its part above the margin: over a beam, none). Each image is taken
  // match_reach_px smaller at each side: the depth stage's block gives the pixels of a surface
  // without texture the disparity of a textured one beside it up to its half-width away (7 px
  // for the block of 15 at matching_scale 1), so a textureless object's unseen image can be that
  // much smaller than the object (a 50 mm cube on the rear beam passed for free when the rows
  // of its image nearest the beam took the beam's disparity: docs/RESULTS.md).
  double match_reach_px = 7.0;
  // The rim check: an object without texture leaves its image less match_reach_px at each side
  // unseen, and the rest of it, its rim, seen only by blocks reaching over its edges into the
  // textured surface behind it. So the seen pixels within match_reach_px - rim_reach_px of an
  // unseen patch are looked at again on the images reduced twice, with a block of rim_block_px
  // there and the second look's criteria (behind_*): a place the searches above find must also
  // hold the object's image less rim_reach_px at each side (the small block's half-width, 1 px
  // at that size, and the reduction's own pixel, at full size) in the unseen pixels and those
  // rim pixels that block did not see through. (With the whole reach alone, any patch of 2 x 2
  // px unseen at the short side's far end could hide a 50 mm cube there, 16 px across.)
  bool rim_check = true;
  int rim_block_px = 3;
  double rim_reach_px = 3.0;
  // The right view check: an object without texture covers its image in the right camera too,
  // shifted by its own disparity. A place the searches above find is ruled out where a pixel of
  // the left image, matched at a disparity at least right_view_behind_px (full size) below the
  // object's (a surface behind it), has its match land in the right image on the object's face
  // less match_reach_px at each side: the block matched there would lie whole on the object's
  // plain face, which cannot give a unique match of a block the matcher found textured. (A
  // surface right behind the object moves with it and rules out little.)
  bool right_view_check = true;
  double right_view_behind_px = 1.0;
  // The photometric test (with the right view check): an object in the box shows the same face
  // to both cameras, so over its face the left image and the right image shifted by its
  // disparity agree up to the noise, whatever its texture. A place the searches find is also
  // ruled out where the left image over the face's image (less photo_edge_px at each side)
  // agrees with the right image markedly better at some disparity behind the face (down to the
  // depth stage's smallest; at least behind_margin_px beyond the face's) than at every disparity
  // the face could have (from its front to photo_depth_extent times its largest side behind it:
  // a cube turned about its vertical axis), and no surface nearer than the face (up to the depth
  // stage's largest disparity) matches itself where the face's right image would be (such a
  // surface could hide the object from the right camera). Costs: the mean squared difference of
  // the two patches less their means; "markedly": by more than 1 + photo_sigmas * sqrt(8 / N),
  // N the pixels compared (at least photo_min_pixels; every other one each way in a patch of 12
  // px or more each way), the spread of the ratio of two such costs of pure noise; where nothing
  // behind agrees better than the patch's own noise (both images'), the noise is the measure.
  // A dim wall whose texture the depth stage's blocks cannot hold above the noise shows it
  // summed over a whole face; a surface without texture agrees with anything and rules out
  // nothing (a plain rear beam's face seen over the front beam). At most photo_max_tests places
  // are judged so per check; the rest stand (a slot whose image is mostly unseen, dim or plain,
  // has many).
  bool photo_check = true;
  double photo_edge_px = 2.0;
  double photo_sigmas = 4.0;
  double photo_depth_extent = 1.5;
  int photo_min_pixels = 16;
  int photo_max_tests = 2000;
  // A box that is cannot_tell for too little of its image measured gets a camera hint
  // (VolumeResult::camera_hint) when more than max_saturated_share of its image is saturated, or
  // when its image's mean grey level is below half of target_mean_grey (the exposure's factor
  // aims at that level: more light raises a dim surface's texture above the sensor's noise). A
  // pixel at or above saturation_share_of_full_scale of the 8-bit scale is saturated.
  double target_mean_grey = 110.0;
  double max_saturated_share = 0.02;
  double saturation_share_of_full_scale = 0.995;
  double min_in_view_share = 0.95;
  double min_measured_share = 0.9;
  double smallest_object_mm = 50.0;
  double flat_object_width_mm = 100.0;
  double flat_object_height_mm = 20.0;

  void Check() const;  // throws std::invalid_argument
};

// Something in the box: a group of pixels that see into it.
struct VolumeObject {
  // "something small" (every extent below small_object_mm) or "an object".
  std::string kind;
  // Its measured points' extent in the box frame (mm, from the box's centre), their size and
  // their centroid in the camera frame (metres).
  Eigen::Vector3d min_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  int pixels = 0;      // at full size
  cv::Rect bounds_px;  // in the rectified left image
};

struct VolumeResult {
  VolumeStatus status = VolumeStatus::kBadInput;
  std::string message;
  VolumeBox box;
  // The beam the box stands on (when it does), as BeamLocator found it.
  bool on_beam = false;
  BeamResult beam;
  // Largest first.
  std::vector<VolumeObject> objects;
  // The share of the box in the camera's view; of the box's image (in view): the shares whose
  // lines of sight saw through it (or onto its faces), into it, were hidden by something in front
  // of it, or were not measured; the largest hidden or unmeasured patch and
  // the size of the smallest object's image at the box's far end it is compared with (the side
  // of the largest square of the image that was not seen, full-size pixels).
  double in_view_share = 0.0;
  double seen_share = 0.0;
  double occupied_share = 0.0;
  double hidden_share = 0.0;
  double unmeasured_share = 0.0;
  int largest_unseen_square_px = 0;
  int smallest_object_image_px = 0;
  // Whether a cube of smallest_object_mm could stand in the box with its image unseen, and how
  // far into the box (its front face, mm from the box's front) and where in the image (the part
  // of its image that would be unseen, less the reach): smallest_object_image_px is its image
  // there (at the far end when there is no such place).
  bool hiding_place_found = false;
  double hiding_place_depth_mm = 0.0;
  cv::Rect hiding_place_px;
  // Whether an unseen patch holds a flat board's image at the far end (width x height, px).
  bool unseen_flat_strip = false;
  cv::Size flat_object_image_px;
  int image_pixels = 0;  // the box's image in view, full size
  // Where the depth stage looked: its window (full size) and per pixel of it at matching_scale
  // what its line of sight did (VolumeResult::Sight), for pictures.
  enum Sight : uint8_t {
    kOutside = 0,
    kSeen = 1,
    kInside = 2,
    kHidden = 3,
    kUnmeasured = 4,
  };
  cv::Rect window_px;
  int scale = 1;
  cv::Mat sight;  // CV_8U
  // The box's image's exposure (mean_grey, saturated_share over exposure_region_px, the window);
  // present, with a factor and the advice, when too little was measured and the image is dim
  // or saturated.
  CameraHint camera_hint;
  StageTimings timings;
};

// Built once per rig; Check may be called from several threads at once.
class VolumeChecker {
 public:
  explicit VolumeChecker(const StereoRig& rig, const VolumeOptions& options = VolumeOptions());

  const VolumeOptions& options() const { return options_; }
  const Rectification& rectification() const { return beam_.rectification(); }
  // The whole rectified left image of a frame (StereoMatcher::RectifiedLeft), for VolumeOverlay.
  cv::Mat RectifiedLeft(const cv::Mat& left) const { return stereo_.RectifiedLeft(left); }

  // A box of `size_m` (width along the beam, height, depth into the rack) standing on the beam
  // whose top front edge is expected at `expected_edge_m` (camera frame, metres): the beam is
  // found first; without it the box cannot be placed (cannot_tell, or bad_input for bad input).
  VolumeResult CheckOnBeam(const cv::Mat& left, const cv::Mat& right, const Eigen::Vector3d& size_m,
                           const Eigen::Vector3d& expected_edge_m) const;
  // A box given in the camera frame.
  VolumeResult Check(const cv::Mat& left, const cv::Mat& right, const VolumeBox& box) const;

  // The box standing on a beam found at `camera_from_beam`.
  VolumeBox BoxOnBeam(const Pose& camera_from_beam, const Eigen::Vector3d& size_m) const;

 private:
  // Check; for a box standing on `beam` (null: none), a dim image's camera hint no higher than
  // keeps the beam's face unsaturated.
  VolumeResult CheckBox(const cv::Mat& left, const cv::Mat& right, const VolumeBox& box,
                        const BeamResult* beam) const;

  VolumeOptions options_;
  BeamLocator beam_;
  StereoMatcher stereo_;  // rectifies the frame
};

}  // namespace pallet
