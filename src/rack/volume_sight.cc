// The volume check's lines of sight through the box (volume_sight.h).
#include "volume_sight.h"

#include <cmath>
#include <limits>
#include <utility>

namespace pallet::volume_internal {

using Sight = VolumeResult::Sight;

Passage Through(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                const Eigen::Vector3d& half) {
  Passage p;
  double enter = 0, leave = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(direction[i]) < 1e-12) {
      if (std::abs(origin[i]) > half[i]) return p;
      continue;
    }
    double a = (-half[i] - origin[i]) / direction[i], b = (half[i] - origin[i]) / direction[i];
    double side = -1;
    if (a > b) {
      std::swap(a, b);
      side = 1;
    }
    if (a > enter) {
      enter = a;
      p.entry_axis = i;
      p.entry_side = side;
    }
    if (b < leave) {
      leave = b;
      p.exit_axis = i;
      p.exit_side = -side;
    }
  }
  p.hits = leave > enter;
  p.enter = enter;
  p.leave = leave;
  return p;
}

// The box's corners in the camera frame.
std::array<Eigen::Vector3d, 8> Corners(const VolumeBox& box) {
  std::array<Eigen::Vector3d, 8> corners;
  const Eigen::Vector3d half = box.size_m / 2;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1 ? 1 : -1) * half.x(), (i & 2 ? 1 : -1) * half.y(),
                            (i & 4 ? 1 : -1) * half.z());
    corners[i] = box.camera_from_volume * c;
  }
  return corners;
}

// The share of the box in the camera's view: of points on a grid through it, those whose image
// lies in the image.
double InViewShare(const RectifiedCamera& cam, const VolumeBox& box, cv::Size image) {
  constexpr int kGrid = 16;
  int in_view = 0;
  for (int i = 0; i < kGrid; ++i) {
    for (int j = 0; j < kGrid; ++j) {
      for (int k = 0; k < kGrid; ++k) {
        const Eigen::Vector3d unit((i + 0.5) / kGrid - 0.5, (j + 0.5) / kGrid - 0.5,
                                   (k + 0.5) / kGrid - 0.5);
        const Eigen::Vector3d p = box.camera_from_volume * unit.cwiseProduct(box.size_m);
        const Eigen::Vector2d uv = cam.Project(p);
        in_view += p.z() > 0 && uv.x() >= 0 && uv.y() >= 0 && uv.x() <= image.width - 1 &&
                   uv.y() <= image.height - 1;
      }
    }
  }
  return static_cast<double>(in_view) / (kGrid * kGrid * kGrid);
}

double FloorMarginM(const VolumeOptions& o, const Eigen::Vector3d& half, double z0, double z1) {
  const double zone = o.floor_margin_depth_mm / 1000.0;
  const bool over_a_beam = z0 < -half.z() + zone || z1 > half.z() - zone;
  return (over_a_beam ? o.floor_margin_mm : o.inside_margin_mm) / 1000.0;
}

// Follows each pixel's line of sight through the box. `disparity` is at matching scale.
SightMap Follow(const VolumeOptions& o, const RectifiedCamera& cam, const VolumeBox& box,
                const DisparityMap& disparity, int scale) {
  SightMap map;
  map.scale = scale;
  map.roi = disparity.roi_px;
  map.sight = cv::Mat(map.roi.size(), CV_8U, cv::Scalar(Sight::kOutside));
  map.points_box_mm = cv::Mat(map.roi.size(), CV_32FC3, cv::Scalar::all(0));
  const Eigen::Matrix3d box_from_camera = box.camera_from_volume.linear().transpose();
  const Eigen::Vector3d origin = -(box_from_camera * box.camera_from_volume.translation());
  const Eigen::Vector3d half = box.size_m / 2;
  const double margin = o.inside_margin_mm / 1000.0;
  for (int y = 0; y < map.roi.height; ++y) {
    const float* d = disparity.disparity_px.ptr<float>(y);
    const uint8_t* valid = disparity.valid.ptr<uint8_t>(y);
    uint8_t* sight = map.sight.ptr<uint8_t>(y);
    cv::Vec3f* point = map.points_box_mm.ptr<cv::Vec3f>(y);
    for (int x = 0; x < map.roi.width; ++x) {
      // The pixel's centre at full size.
      const double u = (map.roi.x + x + 0.5) * scale - 0.5, v = (map.roi.y + y + 0.5) * scale - 0.5;
      const Eigen::Vector3d direction = box_from_camera * cam.Ray(u, v);
      const Passage p = Through(origin, direction, half);
      if (!p.hits) continue;
      if (!valid[x] || !(d[x] > 0)) {
        sight[x] = Sight::kUnmeasured;
        continue;
      }
      const double z = cam.fb / (d[x] * scale);
      // The depth stage's error along the line of sight at that depth, and the margin.
      const double slack = margin + z * z / cam.fb * o.depth_margin_px;
      if (z < p.enter - slack) {
        sight[x] = Sight::kHidden;
        continue;
      }
      if (z > p.leave - slack) {
        sight[x] = Sight::kSeen;
        continue;
      }
      // Inside along the line (from just before its entry: a surface on the entry face is in the
      // box); inside the other faces by the margin.
      const Eigen::Vector3d q = origin + direction * z;
      const double floor_margin = FloorMarginM(o, half, q.z(), q.z());
      bool inside = true;
      for (int i = 0; i < 3 && inside; ++i) {
        const bool entry = i == p.entry_axis;
        const double far_margin = i == 1 ? floor_margin : margin;  // y is down: +y the floor
        if (!(entry && p.entry_side < 0) && q[i] < -half[i] + margin) inside = false;
        if (!(entry && p.entry_side > 0) && q[i] > half[i] - far_margin) inside = false;
      }
      sight[x] = inside ? Sight::kInside : Sight::kSeen;
      if (inside) {
        point[x] = cv::Vec3f(static_cast<float>(q.x() * 1000), static_cast<float>(q.y() * 1000),
                             static_cast<float>(q.z() * 1000));
      }
    }
  }
  return map;
}

}  // namespace pallet::volume_internal
