#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pallet/core/pose.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/synth/scene.h"

namespace pallet {

// What a pixel of the left view sees, in the truth label image.
enum class SurfaceLabel : uint8_t {
  kNothing = 0,
  kPalletFace = 1,   // a front part of the pallet, on the face plane
  kPalletOther = 2,  // any other surface of the pallet (inside the pockets, tops, sides)
  kRack = 3,
  kBack = 4,  // the wall or the pallet behind
  kFloor = 5,
  kLoad = 6,  // load, collar, pocket blockers, fake-face boards
  kForks = 7,
  kNeighbour = 8,
  kOther = 9,  // the scene's extra boxes
};

// The truth of one pocket: its rectangle on the face plane in the camera frame (corners
// top-left, top-right, bottom-right, bottom-left) and projected into the rectified left image.
struct PocketTruth {
  std::array<Eigen::Vector3d, 4> corners_in_camera;
  Eigen::Vector3d center_in_camera = Eigen::Vector3d::Zero();
  std::array<cv::Point2d, 4> corners_px;
  cv::Rect2d bounding_box_px;
  double width_m = 0.0;
  double height_m = 0.0;
  bool blocked = false;
};

// One rendered stereo frame and its exact ground truth. The images are the rectified pair, or
// with raw_distorted the raw pair of `rig`; the truth maps are always on the rectified left grid.
struct RenderedFrame {
  cv::Mat left;  // CV_8U or CV_16U, see SensorOptions
  cv::Mat right;
  StereoRig rig;                // the rig that goes with the images (rectified or raw)
  Rectification rectification;  // of `rig`; the truth's camera frame is its rectified left
  cv::Mat truth_depth_m;        // CV_32F, z in the camera frame, NaN where nothing is seen
  cv::Mat truth_disparity_px;   // CV_32F, f * B / z, NaN where nothing is seen
  cv::Mat truth_labels;         // CV_8U, SurfaceLabel
  bool pallet_present = false;
  PalletSide side = PalletSide::kShort;
  Pose camera_from_pallet = Pose::Identity();
  std::array<Eigen::Vector3d, 4> face_corners_in_camera;  // TL, TR, BR, BL of the bounding rect
  std::array<cv::Point2d, 4> face_corners_px;
  std::array<PocketTruth, 2> pockets;  // left, right
  // The rack's front beam: its frame has its origin on the top front edge at the middle of the
  // bay, x along the edge (the rack's x), y down, z into the rack; the bay's free width is
  // between the uprights.
  bool rack_present = false;
  Pose camera_from_beam = Pose::Identity();
  double bay_width_m = 0.0;
  std::string scene_name;
  std::string appearance;  // what the scene's random appearance drew (empty: none drawn)
  uint64_t seed = 0;
  int frame_index = 0;
};

// Renders frame `frame_index` of `scene` with sensor noise from `seed`: the geometry and the
// textures are the same for every frame; only the noise differs. Deterministic: the same scene,
// seed and frame give the same bytes, whatever the number of threads.
RenderedFrame RenderStereoFrame(const Scene& scene, uint64_t seed, int frame_index = 0);
// Frames first_frame_index, first_frame_index + 1, ... of a still scene, one per seed: the
// views rendered once, the sensor noise drawn per frame. Each is the frame RenderStereoFrame
// gives for its seed and index (the truth maps are shared).
std::vector<RenderedFrame> RenderStillFrames(const Scene& scene, const std::vector<uint64_t>& seeds,
                                             int first_frame_index = 0);

// Writes left.png, right.png, rig.yaml, truth_depth.tiff, truth_disparity.tiff,
// truth_labels.png and truth.json into `directory` (created if needed). Throws InputError when
// it cannot write.
void WriteRenderedFrame(const RenderedFrame& frame, const std::string& directory);

// Reads what WriteRenderedFrame wrote: the images, the rig, and from truth.json the scene name,
// seed, frame, side, whether a pallet is there and its pose (the truth maps are not read).
// Throws InputError naming the file and what is wrong.
RenderedFrame ReadRenderedFrame(const std::string& directory);

// truth.json's text for a frame.
std::string TruthJson(const RenderedFrame& frame);

}  // namespace pallet
