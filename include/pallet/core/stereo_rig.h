#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace pallet {

// One camera's intrinsics: the camera matrix K (pixels) and the lens distortion in OpenCV's
// order (k1 k2 p1 p2 [k3 [k4 k5 k6]]); an empty vector means no distortion.
struct CameraIntrinsics {
  cv::Matx33d K = cv::Matx33d::eye();
  std::vector<double> distortion;
};

// The rectification of a rig as cv::stereoRectify computes it (CALIB_ZERO_DISPARITY): R1/R2
// rotate each raw camera into its rectified frame, P1/P2 project rectified points, Q maps
// (u, v, disparity, 1) to 3D. The rectified left camera is the camera frame of the whole product.
struct Rectification {
  cv::Matx33d R1 = cv::Matx33d::eye();
  cv::Matx33d R2 = cv::Matx33d::eye();
  cv::Matx34d P1;
  cv::Matx34d P2;
  cv::Matx44d Q;

  double FocalPx() const { return P1(0, 0); }
  double CxPx() const { return P1(0, 2); }
  double CyPx() const { return P1(1, 2); }
  // The rectified baseline, positive for a right camera at +x.
  double BaselineM() const { return -P2(0, 3) / P2(0, 0); }
};

// A calibrated stereo pair. R and T map points from the left camera's frame to the right
// camera's (x_right = R * x_left + T), as cv::stereoCalibrate returns them; T is in metres, so a
// right camera 120 mm to the right of the left one has T = (-0.12, 0, 0).
struct StereoRig {
  CameraIntrinsics left;
  CameraIntrinsics right;
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d T = cv::Vec3d(-0.12, 0.0, 0.0);
  cv::Size image_size;

  double BaselineM() const { return cv::norm(T); }

  // Throws std::invalid_argument with a readable sentence when the rig cannot be used: an
  // image size that is not positive, a non-finite number, a focal length that is not positive,
  // a principal point outside the image, a rotation that is not orthonormal, a zero baseline.
  void Check() const;

  // cv::stereoRectify with CALIB_ZERO_DISPARITY and alpha = 0, keeping the image size.
  Rectification ComputeRectification() const;

  // True when the rig needs no rectification: equal K in both cameras, no distortion, R = I and
  // T along -x (within tolerance).
  bool IsRectified(double tolerance = 1e-9) const;
};

// A rig that is already rectified: both cameras have focal length `focal_px`, the principal
// point at the image centre, no distortion, and the right camera `baseline_m` to the right.
StereoRig MakeRectifiedRig(cv::Size image_size, double focal_px, double baseline_m);

// The rectified rig of `rig`: the camera matrices of P1/P2, no distortion, R = I, T = (-B, 0, 0).
// Images rendered or remapped into the rectified frame go with this rig.
StereoRig RectifiedRigOf(const StereoRig& rig);

// The rig's units against what a stereo camera can be (issue 16): `warnings` name a likely unit
// mistake in a rig that may still be right (a baseline outside 20-1000 mm, a focal length outside
// 0.2-5 times the image width); `error` one that cannot be right (a baseline under 1 mm or over
// 10 m: millimetres read as metres, or metres as millimetres).
struct RigUnitCheck {
  std::vector<std::string> warnings;
  std::string error;
};
RigUnitCheck CheckRigUnits(const StereoRig& rig);

// Reads a rig from a YAML (or JSON) file as OpenCV's FileStorage writes it, with the keys
// OpenCV's stereo calibration sample writes: M1 D1 M2 D2 R T (T in metres), plus image_width and
// image_height. R1 R2 P1 P2 Q may be present and are ignored on reading (they are recomputed).
// XML is not read. Throws InputError naming the file, the key and what is wrong.
StereoRig ReadStereoRig(const std::string& path);

// The same from the text of a rig file; `source_name` names it in error messages.
StereoRig ParseStereoRig(const std::string& text, const std::string& source_name);

// Writes `rig` in the format ReadStereoRig reads, with R1 R2 P1 P2 Q of its rectification.
// Throws InputError when the file cannot be written.
void WriteStereoRig(const std::string& path, const StereoRig& rig);

}  // namespace pallet
