// What the right camera's view says about an unseen place (volume_right_view.h).
#include "volume_right_view.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace pallet::volume_internal {

RightView::RightView(const RectifiedCamera& cam, const VolumeBox& box,
                     const DisparityMap& disparity, int scale, double reach_px, double behind_px)
    : cam_(cam),
      disparity_(disparity),
      box_(box),
      box_from_camera_(box.camera_from_volume.linear().transpose()),
      origin_(-(box_from_camera_ * box.camera_from_volume.translation())),
      roi_(disparity.roi_px),
      scale_(scale),
      reach_px_(reach_px),
      behind_px_(behind_px) {}

void RightView::MakeLanded() const {
  const cv::Mat& d = disparity_.disparity_px;
  double most = 0;
  if (!d.empty()) cv::minMaxLoc(d, nullptr, &most, nullptr, nullptr, disparity_.valid);
  const int reach = static_cast<int>(std::ceil(std::max(0.0, most))) + 1;
  x0_ = roi_.x - reach;
  landed_ =
      cv::Mat(d.rows, d.cols + reach, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  const bool completion = !disparity_.completed.empty();
  for (int y = 0; y < d.rows; ++y) {
    const float* row = d.ptr<float>(y);
    const uint8_t* valid = disparity_.valid.ptr<uint8_t>(y);
    const uint8_t* completed = completion ? disparity_.completed.ptr<uint8_t>(y) : nullptr;
    float* landed = landed_.ptr<float>(y);
    for (int x = 0; x < d.cols; ++x) {
      // A disparity a plane gave (completion) is not a match of the pixel's own block.
      if (!valid[x] || !(row[x] > 0) || (completed && completed[x])) continue;
      const long column = std::lround(roi_.x + x - row[x]) - x0_;
      if (column < 0 || column >= landed_.cols) continue;
      landed[column] = std::min(landed[column], static_cast<float>(row[x] * scale_));
    }
  }
}

bool RightView::RulesOut(double t, const Eigen::Vector2d& centre_px,
                         const Eigen::Vector2d& face_m) const {
  // The face's centre: where the line of sight through centre_px meets the cross-section.
  const Eigen::Vector3d direction = box_from_camera_ * cam_.Ray(centre_px.x(), centre_px.y());
  if (!(std::abs(direction.z()) > 1e-12)) return false;
  const double along = (t - origin_.z()) / direction.z();
  if (!(along > 0)) return false;
  const Eigen::Vector3d centre = origin_ + along * direction;
  // Its corners in the right image (full size) and their disparities: a, b the corners at -x,
  // +x of the face; top, bottom those at -y, +y.
  std::array<double, 4> u{}, v{};
  double least_disparity = std::numeric_limits<double>::infinity();
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d corner(centre.x() + (c & 1 ? 0.5 : -0.5) * face_m.x(),
                                 centre.y() + (c & 2 ? 0.5 : -0.5) * face_m.y(), t);
    const Eigen::Vector3d p = box_.camera_from_volume * corner;
    if (!(p.z() > 0)) return false;
    const Eigen::Vector2d uv = cam_.Project(p);
    const double disparity = cam_.fb / p.z();
    least_disparity = std::min(least_disparity, disparity);
    u[c] = uv.x() - disparity;
    v[c] = uv.y();
  }
  // The rectangle surely inside the face's right image (the inner sides of its quad), less the
  // block's reach at each side: a block centred there lies whole on the face.
  auto inner = [](double a0, double a1, double b0, double b1, double* lo, double* hi) {
    if (a0 + a1 <= b0 + b1) {
      *lo = std::max(a0, a1);
      *hi = std::min(b0, b1);
    } else {
      *lo = std::max(b0, b1);
      *hi = std::min(a0, a1);
    }
  };
  double x_lo, x_hi, y_lo, y_hi;
  inner(u[0], u[2], u[1], u[3], &x_lo, &x_hi);
  inner(v[0], v[1], v[2], v[3], &y_lo, &y_hi);
  x_lo += reach_px_;
  x_hi -= reach_px_;
  y_lo += reach_px_;
  y_hi -= reach_px_;
  if (!(x_lo <= x_hi && y_lo <= y_hi)) return false;
  if (landed_.empty()) MakeLanded();
  // To the map's pixels (those whose centres lie in the rectangle).
  auto to_map = [&](double q) { return (q + 0.5) / scale_ - 0.5; };
  const int c0 = std::max(0, static_cast<int>(std::ceil(to_map(x_lo))) - x0_);
  const int c1 = std::min(landed_.cols - 1, static_cast<int>(std::floor(to_map(x_hi))) - x0_);
  const int r0 = std::max(0, static_cast<int>(std::ceil(to_map(y_lo))) - roi_.y);
  const int r1 = std::min(landed_.rows - 1, static_cast<int>(std::floor(to_map(y_hi))) - roi_.y);
  const float behind = static_cast<float>(least_disparity - behind_px_);
  for (int y = r0; y <= r1; ++y) {
    const float* landed = landed_.ptr<float>(y);
    for (int x = c0; x <= c1; ++x) {
      if (landed[x] < behind) return true;
    }
  }
  return false;
}

}  // namespace pallet::volume_internal
