#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "pallet/core/pose.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/synth/scene.h"
#include "pallet/synth/sensor.h"

namespace pallet {

// A printed chessboard: `inner_corners_x` by `inner_corners_y` inner corners, squares of
// `square_m`, a white margin around the squares, on a thin rigid plate. The board's frame has its
// origin at the first inner corner, x along a row of corners, y along a column, z into the
// plate (the printed side faces -z).
struct ChessboardSpec {
  int inner_corners_x = 9;
  int inner_corners_y = 6;
  double square_m = 0.025;
  double margin_m = 0.02;
  double thickness_m = 0.004;
  double white_albedo = 0.8;
};

// The inner corners in the board's frame, row by row, as cv::calibrateCamera takes them.
std::vector<cv::Point3f> ChessboardCorners(const ChessboardSpec& board);

struct ChessboardRenderOptions {
  SensorOptions sensor;
  int supersampling = 3;
  // Each of a pixel's rays in its own column and row of the pixel (n-rooks). On the regular n x n
  // grid an edge square to the image moves in steps of 1/n pixel, so a board held square to the
  // camera has its corners up to 1/(2n) pixel off: at n = 2 that alone shifts the calibrated
  // principal points by about a pixel. A real sensor integrates its pixels' area, with no steps.
  bool rotated_sample_grid = true;
  double lens_blur_sigma_px = 0.5;
  // Uniform light, and a lamp beside the camera (camera frame), as in Scene.
  double ambient = 1200.0;
  std::vector<LightSpec> lights = {{"lamp", Eigen::Vector3d(0.3, -0.2, 0.0), 300.0, true}};
};

struct StereoImages {
  cv::Mat left;
  cv::Mat right;
};

// Renders the raw images, with the rig's lens distortion, of a board at `left_from_board` (in
// the raw left camera's frame, metres). The noise depends on (seed, view_index) alone.
StereoImages RenderChessboardView(const StereoRig& rig, const ChessboardSpec& board,
                                  const Pose& left_from_board,
                                  const ChessboardRenderOptions& options, uint64_t seed,
                                  int view_index);

}  // namespace pallet
