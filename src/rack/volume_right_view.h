#pragma once

// Internal to the volume check (src/rack/volume.cc): what the right camera's view says about a
// place where the left image leaves an object without texture unseen
// (VolumeOptions::right_view_check).
//
// An object without texture in the box covers its image in the right camera too, shifted left by
// its own disparity. A pixel of the left image that the depth stage matched, at a disparity
// clearly smaller than the object's (a surface behind it), matched its block with the right
// image's block at that disparity; a block lying whole on the object's plain face in the right
// image cannot have matched a block that the matcher found textured and unique. So where such a
// match lands whole on the object's right image, less the block's reach at each side, the object
// is not there, however unseen its left image is. A surface behind it but near (the neighbour's
// side seen through the box's side) moves little between the two images and rules out little;
// a far one rules out more.
#include <array>
#include <cstdint>
#include <unordered_map>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pallet/core/rectified_camera.h"
#include "pallet/rack/volume.h"
#include "pallet/stereo/disparity.h"

namespace pallet::volume_internal {

// The photometric test (VolumeOptions::photo_check): an object in the box shows the same face to
// both cameras, so where it stands the left image over its face and the right image over the
// face shifted by its disparity agree up to the sensor's noise, whatever its texture (none, or
// too faint for the depth stage). Where the left image over the place agrees with the right
// image markedly better at some disparity behind the object (the surface the line of sight
// really lands on, its faint texture summed over the whole face) than at any disparity the
// object's face could have, and the right image where the object's face would be is not a
// surface nearer than the object either (one that would hide the object from the right camera
// and match itself there), the object is not there. Costs are the mean squared difference of
// the two images' patches less their means (an offset between the cameras cancels); "markedly"
// is by more than 1 + sigmas * sqrt(8 / N), N the pixels compared: sqrt(8 / N) is the spread of
// the ratio of two such costs of pure noise. Where nothing behind agrees better than the noise
// (the far surface hidden from the right camera), the patch's own noise (both images') is what
// agreement is.
struct PhotoTest {
  // The rectified frame (CV_32F, whole rows; the rows `rows` filled).
  cv::Mat left, right;
  cv::Range rows;
  // The face's image is taken edge_px smaller at each side; a patch of fewer than min_pixels is
  // not judged. The object's face may reach depth_extent times its largest side behind its front
  // (a cube turned about its vertical axis), and its disparities margin_px beyond that at either
  // end. (VolumeOptions' photo_* and behind_margin_px: PhotoTestFor.)
  double edge_px = 0.0;
  int min_pixels = 0;
  double sigmas = 0.0;
  double depth_extent = 0.0;
  double margin_px = 0.0;
  // The disparities the depth stage searched (full size): behind the object down to the
  // smallest; a surface nearer than the object up to the largest.
  double min_disparity_px = 0.0, max_disparity_px = 0.0;
  // At most this many patches are judged per check (the rest stand: the work is bounded where
  // the unseen image is large, a dim or plain slot).
  int max_tests = 0;
};

// The test's settings from the options (the images, rows and disparities left to the caller).
inline PhotoTest PhotoTestFor(const VolumeOptions& o) {
  PhotoTest p;
  p.edge_px = o.photo_edge_px;
  p.min_pixels = o.photo_min_pixels;
  p.sigmas = o.photo_sigmas;
  p.depth_extent = o.photo_depth_extent;
  p.margin_px = o.behind_margin_px;
  p.max_tests = o.photo_max_tests;
  return p;
}

class RightView {
 public:
  // `disparity` at matching scale `scale` (its window the sight map's); reach_px: the matcher's
  // block's half-width (full size); behind_px: how much smaller a disparity must be than the
  // object's to be behind it (full size). The map of where matches land is made when a place is
  // first asked about (most frames ask about none). `disparity` must outlive the view.
  RightView(const RectifiedCamera& cam, const VolumeBox& box, const DisparityMap& disparity,
            int scale, double reach_px, double behind_px);
  // With the photometric test too (`photo` must outlive the view; null: without it).
  void SetPhotoTest(const PhotoTest* photo) { photo_ = photo; }

  // Whether the right image rules out an object without texture (with the photometric test, an
  // object of any texture) whose front face, face_m wide and high (box frame x and y), lies in
  // the box's cross-section at depth t (box frame, metres) with the centre of its left image at
  // centre_px (full size).
  bool RulesOut(double t, const Eigen::Vector2d& centre_px, const Eigen::Vector2d& face_m) const;

 private:
  void MakeLanded() const;
  // The face's centre in the box frame; false when the line of sight misses the cross-section.
  bool FaceCentre(double t, const Eigen::Vector2d& centre_px, Eigen::Vector3d* centre) const;
  // The face's corners in the camera frame (bit 0 of the index: +x, bit 1: +y of the face), all
  // in front of the camera.
  using FaceCorners = std::array<Eigen::Vector3d, 4>;
  bool LandedRulesOut(const FaceCorners& corners) const;
  bool PhotoRulesOut(const FaceCorners& corners, const Eigen::Vector2d& face_m) const;
  // The photometric test of the left image's `patch` for a face whose disparities lie in
  // [face_lo, face_hi] half pixels.
  bool PhotoJudge(const cv::Rect& patch, int face_lo, int face_hi) const;

  const RectifiedCamera& cam_;
  const DisparityMap& disparity_;
  const VolumeBox& box_;
  Eigen::Matrix3d box_from_camera_;
  Eigen::Vector3d origin_;  // the camera's centre in the box frame
  // Per pixel of the right image (the window's rows, columns from column x0_ on, at matching
  // scale): the smallest disparity (full size) of a left pixel whose own match landed there;
  // infinity where none did.
  mutable cv::Mat landed_;
  mutable int x0_ = 0;
  cv::Rect roi_;
  int scale_ = 1;
  double reach_px_ = 0, behind_px_ = 0;
  const PhotoTest* photo_ = nullptr;
  mutable std::unordered_map<uint64_t, bool> photo_judged_;
  mutable int photo_tests_ = 0;
};

}  // namespace pallet::volume_internal
