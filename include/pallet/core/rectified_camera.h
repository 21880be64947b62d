#pragma once

// The rectified left camera's pinhole, for the stages that cast rays and project points: its
// focal lengths and principal point, and f * baseline (disparity x depth).
#include <Eigen/Core>

#include "pallet/core/stereo_rig.h"

namespace pallet {

struct RectifiedCamera {
  double f = 0, fy = 0, cx = 0, cy = 0, fb = 0;  // pixels; fb = f * baseline in px * m
  explicit RectifiedCamera(const Rectification& r)
      : f(r.FocalPx()),
        fy(r.P1(1, 1)),
        cx(r.CxPx()),
        cy(r.CyPx()),
        fb(r.FocalPx() * r.BaselineM()) {}
  Eigen::Vector3d Ray(double u, double v) const { return {(u - cx) / f, (v - cy) / fy, 1.0}; }
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const {
    return {cx + f * p.x() / p.z(), cy + fy * p.y() / p.z()};
  }
};

namespace locate {
// Rays of the rectified left camera.
using Camera = RectifiedCamera;
}  // namespace locate

}  // namespace pallet
