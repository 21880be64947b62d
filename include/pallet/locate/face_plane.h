#pragma once

// The locate pipeline's face-plane stage: the front face's plane in the depth stage's cloud.
#include <string>

#include <Eigen/Core>

#include "pallet/stereo/point_cloud.h"
#include "pallet/stereo/search_window.h"

namespace pallet {

// The front face's plane: RANSAC (PCL) over a subsample of the window's points, for planes whose
// normal is within max_tilt_deg of the optical axis (a vertical face turned towards the camera),
// then least-squares refits on the points near it (every other pixel along rows and columns).
struct FacePlaneOptions {
  int sample_step_px = 3;  // every n-th pixel along rows and columns goes into RANSAC
  double ransac_distance_mm = 6.0;
  double max_tilt_deg = 20.0;
  int ransac_max_iterations = 200;
  // A point this near the plane (along the plane's normal) is on the face plane.
  double on_plane_mm = 8.0;
  // Fewer points on the plane than this share of the face's expected area (in pixels) means
  // nothing there is a face.
  double min_face_share = 0.25;
  // Where the plane crosses the optical axis must lie within the search window's depths, widened
  // by this (a face yawed in the envelope crosses the axis a little beyond the window's range).
  double depth_tolerance_mm = 100.0;
  void Check() const;
};

namespace locate {

// A plane n . p = distance in the camera frame, n a unit vector pointing away from the camera.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double distance_m = 0.0;
  int inliers = 0;
  double SignedDistance(const Eigen::Vector3d& p) const { return normal.dot(p) - distance_m; }
};

// The front face's plane from the organised cloud. Returns false with a sentence when there is
// no plane facing the camera with enough points inside the window's depth range.
bool FitFacePlane(const FacePlaneOptions& options, const OrganizedCloud& cloud,
                  const SearchWindow& window, double expected_face_pixels, Plane* plane,
                  std::string* why);

}  // namespace locate
}  // namespace pallet
