#pragma once

// The refinement's evidence (internal): the face's cells of depth-stage pixels and the sub-pixel
// edge points along the model's edges, gathered around a pose (pose_evidence.cc); the Ceres
// problem over them is pose_refiner.cc.
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "locate_internal.h"

namespace pallet::locate {

struct PlaneCell {
  double u, v, d;
  int part = 0;  // the index of the face's solid rectangle it lies on
};

struct EdgePoint {
  Eigen::Vector3d q;
  Eigen::Vector2d e, g;
  bool right = false;  // found in the right image
  int edge = 0;        // the model edge's index
};

// The disparity the face plane of `pose` predicts, affine in the pixel: a u + b v + c.
struct PlaneDisparityModel {
  double a = 0, b = 0, c = 0;
  PlaneDisparityModel(const Camera& camera, const Pose& pose) {
    const Eigen::Vector3d n = pose.linear().col(2);
    const double k = camera.fb / n.dot(pose.translation());
    a = k * n.x() / camera.f;
    b = k * n.y() / camera.fy;
    c = k * (n.z() - n.x() * camera.cx / camera.f - n.y() * camera.cy / camera.fy);
  }
  double operator()(double u, double v) const { return a * u + b * v + c; }
};

// An edge point's group: its model edge, in the left or the right image.
inline int GroupOf(const EdgePoint& e) { return 2 * e.edge + (e.right ? 1 : 0); }

// Edge points of the left image that fix x (vertical edges) and y; the right image's fix the
// depth as the face cells do.
struct EvidenceCount {
  int across_x = 0, across_y = 0, right = 0;
};
EvidenceCount CountEvidence(const std::vector<EdgePoint>& edges);

// What a pose's refinement measures on: the face cells and edge points of the face at a pose.
class PoseEvidence {
 public:
  PoseEvidence(const PoseRefinementOptions& o, const PalletFace& face, const Camera& camera,
               const cv::Mat& left, const OrganizedCloud& cloud, double on_plane_mm,
               const PhotoEvidence* photo);

  // The side of a face cell in pixels at the distance of `pose`.
  int CellPx(const Pose& pose) const;
  // Face pixels, averaged in cells: inside the solid parts (inset by a few pixels' footprint)
  // and on the plane of `pose`.
  std::vector<PlaneCell> PlaneCells(const Pose& pose) const;
  // Disparity at a pixel of the window (NaN outside it or where invalid).
  float DisparityAt(const Eigen::Vector2d& uv) const;
  // The strongest step of `image` across an edge at `u0` (normal g, searched n_steps of `step`
  // pixels each way) on a profile averaged along it: its sub-pixel position and its signed
  // strength (grey levels over one pixel, 8-bit scale). With `sign` (+1 or -1) only steps of
  // that sign count. False when the strongest lies at the search's end or is below min_step.
  bool FindStep(const cv::Mat& image, const Eigen::Vector2d& u0, const Eigen::Vector2d& g,
                int n_steps, double step, int sign, double min_step, Eigen::Vector2d* e,
                double* strength) const;
  // Sub-pixel edge points along every model edge, searched across the projection of `pose`.
  std::vector<EdgePoint> EdgePoints(const Pose& pose, double search_px, int* candidates) const;

 private:
  const PoseRefinementOptions& o_;
  const PalletFace& face_;
  const Camera& camera_;
  const cv::Mat& left_;
  const OrganizedCloud& cloud_;
  double on_plane_m_;
  const PhotoEvidence* photo_;
  double photo_offset_px_;
  double scale_ = 1.0;
};

}  // namespace pallet::locate
