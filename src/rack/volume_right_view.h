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
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pallet/core/rectified_camera.h"
#include "pallet/rack/volume.h"
#include "pallet/stereo/disparity.h"

namespace pallet::volume_internal {

class RightView {
 public:
  // `disparity` at matching scale `scale` (its window the sight map's); reach_px: the matcher's
  // block's half-width (full size); behind_px: how much smaller a disparity must be than the
  // object's to be behind it (full size). The map of where matches land is made when a place is
  // first asked about (most frames ask about none). `disparity` must outlive the view.
  RightView(const RectifiedCamera& cam, const VolumeBox& box, const DisparityMap& disparity,
            int scale, double reach_px, double behind_px);

  // Whether the right image rules out an object without texture whose front face, face_m wide
  // and high (box frame x and y), lies in the box's cross-section at depth t (box frame, metres)
  // with the centre of its left image at centre_px (full size).
  bool RulesOut(double t, const Eigen::Vector2d& centre_px, const Eigen::Vector2d& face_m) const;

 private:
  void MakeLanded() const;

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
};

}  // namespace pallet::volume_internal
