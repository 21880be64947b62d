#pragma once

// Internal to the volume check (src/rack/volume.cc): the box's lines of sight, each pixel's
// followed through the box to what the depth stage measured along it.
#include <array>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pallet/core/rectified_camera.h"
#include "pallet/rack/volume.h"
#include "pallet/stereo/disparity.h"

namespace pallet::volume_internal {

// A line of sight through the box (in the box frame), its camera depth (the ray's z, as
// disparity gives it) where it enters and leaves, and the axis and side it enters by.
struct Passage {
  bool hits = false;
  double enter = 0, leave = 0;
  int entry_axis = 0, exit_axis = 0;
  double entry_side = 0, exit_side = 0;  // -1 or +1: the face at -half or +half of the axis
};

// Where the line origin + t direction (box frame) passes through the box of half sizes `half`
// centred at the origin: hits = false when it misses.
Passage Through(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                const Eigen::Vector3d& half);

// The box's corners in the camera frame.
std::array<Eigen::Vector3d, 8> Corners(const VolumeBox& box);

// The share of the box in the camera's view: of points on a grid through it, those whose image
// lies in the image.
double InViewShare(const RectifiedCamera& cam, const VolumeBox& box, cv::Size image);

// The frame at matching scale, and what its lines of sight did.
struct SightMap {
  cv::Mat sight;          // CV_8U, Sight per window pixel
  cv::Mat points_box_mm;  // CV_32FC3, the measured point in the box frame where inside
  int scale = 1;
  cv::Rect roi;  // at matching scale
};

// The margin (metres) above the box's floor for something whose depth along the box (box
// frame, metres) spans [z0, z1]: floor_margin_mm where that reaches within floor_margin_depth_mm
// of the box's front or far end (the beams' tops), inside_margin_mm elsewhere.
double FloorMarginM(const VolumeOptions& o, const Eigen::Vector3d& half, double z0, double z1);

// Follows each pixel's line of sight through the box. `disparity` is at matching scale.
SightMap Follow(const VolumeOptions& o, const RectifiedCamera& cam, const VolumeBox& box,
                const DisparityMap& disparity, int scale);

}  // namespace pallet::volume_internal
