#pragma once

// The images' own evidence through a plane of the face: whether the left image's windows agree
// with the right image at the plane's disparity (photo-consistency), and how much they disagree
// over a part of the face. The face template, the pockets' voids, the edge alignment and the
// refinement judge with it what the depth stage did not measure.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/pose.h"
#include "pallet/core/rectified_camera.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/image_noise.h"

namespace pallet {

namespace locate {

// The images behind the template's photo-consistency test (FaceTemplateOptions): the
// rectified images (CV_32F, only the rows `rows` filled), the factor that takes their grey levels
// to the 8-bit scale, and the left image's noise on that scale.
// The thresholds are FaceTemplateOptions' photo_* ones.
struct PhotoEvidence {
  cv::Mat left, right;
  cv::Range rows;
  double scale = 1.0;
  NoiseModel noise;
  int window_px = 9;
  double min_zncc = 0.85, max_residual_ratio = 1.5, min_signal_ratio = 1.6;
};

// Whether the left image's window around (u, v), textured in both images, agrees with the right
// image at disparity d; unknown for a flat window (variance below min_signal_ratio times the
// noise's, PhotoEvidence's own for 0) or one that reaches beyond the images.
enum class PhotoVerdict { kUnknown, kAgrees, kDisagrees };
PhotoVerdict JudgePhoto(const PhotoEvidence& photo, int u, int v, double d,
                        double min_signal_ratio = 0.0);
// The stricter test of a pocket's void: a window textured at min_signal_ratio times the noise
// disagrees when its ZNCC at d is below max_void_zncc, and agrees only when its ZNCC there is at
// least PhotoEvidence::min_zncc and better by `uniqueness` than at d +- uniqueness_px (a texture
// that matches all along the row, such as grain along a board, says nothing).
struct VoidTest {
  double min_signal_ratio = 4.0;
  double max_void_zncc = 0.5;
  double uniqueness_px = 3.0;
  double uniqueness = 0.1;
};
PhotoVerdict JudgeVoid(const PhotoEvidence& photo, int u, int v, double d, const VoidTest& test);
// JudgePhoto(...) == kAgrees.
bool PhotoConsistent(const PhotoEvidence& photo, int u, int v, double d);

// The images' disagreement through the face plane of `pose` over a rectangle (inset by
// inset_m), sampled every `step` pixels: the squared difference of the left image and the right
// one at the plane's disparity (or within tolerance_px of it in 0.5 px steps, where that is
// smallest: a pose a little off in depth), added up, and what the images' noise alone would give
// (both on the 8-bit scale). Their ratio is about 1 where the rectangle lies on the plane or is
// flat, and above it where a textured surface or an occluding edge lies off it.
// The same against unrelated pixels of the right image (12 px along the row either way): what
// the texture gives where the images do not correspond. A part lies off the plane when its
// ratio is high and its excess over the noise is a good share of the unrelated one's (a
// textured part a fraction of a pixel off in disparity differs too, but much less than that).
struct PlaneResidual {
  double squared = 0.0, expected = 0.0;
  double unrelated_squared = 0.0, unrelated_expected = 0.0;
  int samples = 0;
  double Ratio() const { return expected > 0 ? squared / expected : 0.0; }
  // (squared - expected) over (unrelated_squared - unrelated_expected), per sample.
  double ShareOfUnrelated() const {
    const double unrelated = (unrelated_squared - unrelated_expected) / 2;
    return unrelated > 0 ? (squared - expected) / unrelated : 1.0;
  }
  void Add(const PlaneResidual& o) {
    squared += o.squared;
    expected += o.expected;
    unrelated_squared += o.unrelated_squared;
    unrelated_expected += o.unrelated_expected;
    samples += o.samples;
  }
};
PlaneResidual ResidualThroughPlane(const Camera& camera, const PhotoEvidence& photo,
                                   const Pose& pose, const FaceRect& rect, double inset_m, int step,
                                   double tolerance_px);

// The mean grey level (8-bit scale) of the left image over the rectangles (inset by inset_m)
// of the face of `pose`, sampled every `step` pixels.
double MeanGrey(const Camera& camera, const PhotoEvidence& photo, const Pose& pose,
                const std::vector<FaceRect>& rects, double inset_m, int step);

}  // namespace locate
}  // namespace pallet
