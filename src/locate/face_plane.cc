// The front face's plane: PCL's RANSAC for a plane perpendicular to the optical axis (within a
// tilt), then a least-squares refit on every point of the window near it. The only translation
// unit of the library that includes PCL.
#include <cmath>
#include <sstream>
#include <string>

#include <pcl/ModelCoefficients.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <Eigen/Eigenvalues>

#include "locate_internal.h"

namespace pallet::locate {
namespace {

// The least-squares plane of the points within `band_m` of `plane`, on every other row and
// column; false when too few. plane->inliers counts them as if every pixel had been used.
bool RefitPlane(const OrganizedCloud& cloud, double band_m, Plane* plane) {
  // The sums in scalars (the compiler keeps them in registers; Eigen's 3x3 accumulation kept
  // them on the stack): coordinates and the upper triangle of their outer product.
  double sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  int n = 0;
  for (int y = 0; y < cloud.points_m.rows; y += 2) {
    const cv::Vec3f* p = cloud.points_m.ptr<cv::Vec3f>(y);
    const uint8_t* valid = cloud.valid.ptr<uint8_t>(y);
    for (int x = (y / 2) % 2; x < cloud.points_m.cols; x += 2) {
      if (!valid[x]) continue;
      const double qx = p[x][0], qy = p[x][1], qz = p[x][2];
      if (std::abs(plane->SignedDistance({qx, qy, qz})) > band_m) continue;
      sx += qx;
      sy += qy;
      sz += qz;
      sxx += qx * qx;
      sxy += qx * qy;
      sxz += qx * qz;
      syy += qy * qy;
      syz += qy * qz;
      szz += qz * qz;
      ++n;
    }
  }
  if (n < 3) return false;
  const Eigen::Vector3d mean = Eigen::Vector3d(sx, sy, sz) / n;
  Eigen::Matrix3d outer;
  outer << sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz;
  const Eigen::Matrix3d scatter = outer / n - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  Eigen::Vector3d normal = solver.eigenvectors().col(0);
  if (normal.z() < 0) normal = -normal;
  plane->normal = normal;
  plane->distance_m = normal.dot(mean);
  plane->inliers = 4 * n;
  return true;
}

}  // namespace

bool FitFacePlane(const FacePlaneOptions& options, const OrganizedCloud& cloud,
                  const SearchWindow& window, double expected_face_pixels, Plane* plane,
                  std::string* why) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr points(new pcl::PointCloud<pcl::PointXYZ>);
  const int step = std::max(1, options.sample_step_px);
  for (int y = 0; y < cloud.points_m.rows; y += step) {
    const cv::Vec3f* p = cloud.points_m.ptr<cv::Vec3f>(y);
    const uint8_t* valid = cloud.valid.ptr<uint8_t>(y);
    for (int x = (y / step) % step; x < cloud.points_m.cols; x += step) {
      if (valid[x]) points->push_back(pcl::PointXYZ(p[x][0], p[x][1], p[x][2]));
    }
  }
  const double min_points = options.min_face_share * expected_face_pixels;
  std::ostringstream message;
  if (points->size() < 3 || points->size() * step * step < min_points) {
    message << "too few points in the search window for a face (" << cloud.ValidCount()
            << " valid pixels, a face needs about " << static_cast<int>(min_points) << ")";
    *why = message.str();
    return false;
  }

  pcl::SACSegmentation<pcl::PointXYZ> segmentation;
  segmentation.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  segmentation.setMethodType(pcl::SAC_RANSAC);
  segmentation.setAxis(Eigen::Vector3f(0.0f, 0.0f, 1.0f));
  segmentation.setEpsAngle(options.max_tilt_deg * M_PI / 180.0);
  segmentation.setDistanceThreshold(options.ransac_distance_mm / 1000.0);
  segmentation.setMaxIterations(options.ransac_max_iterations);
  segmentation.setOptimizeCoefficients(false);
  segmentation.setInputCloud(points);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  segmentation.segment(inliers, coefficients);
  if (inliers.indices.empty() || coefficients.values.size() != 4) {
    *why = "no plane facing the camera in the search window";
    return false;
  }
  // PCL's plane is a x + b y + c z + d = 0 with (a, b, c) a unit vector.
  Eigen::Vector3d normal(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  double distance = -coefficients.values[3];
  if (normal.z() < 0) {
    normal = -normal;
    distance = -distance;
  }
  plane->normal = normal.normalized();
  plane->distance_m = distance / normal.norm();
  // Two refits: the first on RANSAC's band, the second on the final band.
  if (!RefitPlane(cloud, options.ransac_distance_mm / 1000.0, plane) ||
      !RefitPlane(cloud, options.on_plane_mm / 1000.0, plane)) {
    *why = "no plane facing the camera in the search window";
    return false;
  }
  if (plane->inliers < min_points) {
    message << "the largest plane facing the camera has " << plane->inliers
            << " points, a face needs about " << static_cast<int>(min_points);
    *why = message.str();
    return false;
  }
  const double tilt = std::acos(std::min(1.0, plane->normal.z())) * 180.0 / M_PI;
  if (tilt > options.max_tilt_deg) {
    message << "the largest plane is tilted " << tilt << " degrees from facing the camera";
    *why = message.str();
    return false;
  }
  // Where the plane crosses the optical axis must be inside the window's depth range.
  const double z_axis = plane->distance_m / plane->normal.z();
  const double tolerance_m = options.depth_tolerance_mm / 1000.0;
  if (z_axis < window.min_depth_m - tolerance_m || z_axis > window.max_depth_m + tolerance_m) {
    message << "the largest plane lies at " << z_axis * 1000.0 << " mm, outside the window's "
            << window.min_depth_m * 1000.0 << "-" << window.max_depth_m * 1000.0 << " mm";
    *why = message.str();
    return false;
  }
  return true;
}

}  // namespace pallet::locate
