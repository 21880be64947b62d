#pragma once

// A rendered frame and its depth stage, for the tests of the locate stages taken alone (the face
// plane, the face template, the pose refiner).
#include <string>

#include "pallet/core/rectified_camera.h"
#include "pallet/locate/localizer.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet::testing {

struct StageFrame {
  RenderedFrame frame;
  StereoResult stereo;
  double face_pixels = 0.0;  // the face's solid parts at the expected depth, pixels
  const PalletFace& Face() const { return StandardEurPallet().Face(frame.side); }
  locate::Camera Camera() const { return locate::Camera(frame.rig.ComputeRectification()); }
};

// `scene` (a file of scenes/), rendered with `seed`, and its depth stage around the side's
// nominal position.
inline StageFrame MakeStageFrame(const std::string& scene, uint64_t seed = 3) {
  StageFrame s;
  s.frame = RenderStereoFrame(LoadScene(std::string(PALLET_SOURCE_DIR) + "/scenes/" + scene), seed);
  const LocalizerOptions options;
  const StereoMatcher matcher(s.frame.rig, options.stereo);
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(options.envelope, s.frame.side);
  s.stereo = matcher.Run(s.frame.left, s.frame.right, s.frame.side, expected);
  double solid_area = 0.0;
  for (const FaceRect& r : s.Face().solid_rects) solid_area += r.Width() * r.Height();
  const double px_per_m = s.Camera().f / expected.z();
  s.face_pixels = solid_area * px_per_m * px_per_m;
  return s;
}

}  // namespace pallet::testing
