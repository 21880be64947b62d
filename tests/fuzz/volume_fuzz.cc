// `pallet check-volume`'s values (src/apps/frame_input.cc's ParseMillimetres3 for --volume-mm,
// --center-mm and --expect-mm) and the volume they describe, checked by VolumeChecker on a small
// textured frame: a bad value must come back as UsageError, any volume (behind the camera,
// enormous, flat, partly out of view, non-finite) as a status, never an exception or a crash.
//
// The input: up to three lines, the --volume-mm, --center-mm and --expect-mm texts.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "frame_input.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/rack/volume.h"

namespace {

// A 160 x 120 rectified rig and a frame of random texture, the right view 17 columns over (a
// plane about 1 m away at f = 140 px and B = 0.12 m).
struct Frame {
  pallet::StereoRig rig = pallet::MakeRectifiedRig(cv::Size(160, 120), 140.0, 0.12);
  cv::Mat left, right;
  Frame() {
    cv::Mat wide(120, 200, CV_8U);
    cv::RNG rng(7);
    rng.fill(wide, cv::RNG::UNIFORM, 0, 255);
    left = wide.colRange(20, 180).clone();
    right = wide.colRange(37, 197).clone();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Frame frame;
  static const pallet::VolumeChecker checker(frame.rig);
  std::vector<std::string> lines;
  std::stringstream stream(std::string(reinterpret_cast<const char*>(data), size));
  for (std::string line; lines.size() < 3 && std::getline(stream, line);) lines.push_back(line);
  while (lines.size() < 3) lines.emplace_back();
  Eigen::Vector3d size_m, center_m, expected_m;
  try {
    size_m = pallet::apps::ParseMillimetres3(lines[0], "--volume-mm", "W,H,D");
    center_m = pallet::apps::ParseMillimetres3(lines[1], "--center-mm", "X,Y,Z");
    expected_m = pallet::apps::ParseExpectMm(lines[2]);
  } catch (const std::invalid_argument&) {  // UsageError
    return 0;
  }
  pallet::VolumeBox box;
  box.camera_from_volume = pallet::Pose(Eigen::Translation3d(center_m));
  box.size_m = size_m;
  const pallet::VolumeResult placed = checker.Check(frame.left, frame.right, box);
  const pallet::VolumeResult on_beam =
      checker.CheckOnBeam(frame.left, frame.right, size_m, expected_m);
  static_cast<void>(placed);
  static_cast<void>(on_beam);
  return 0;
}
