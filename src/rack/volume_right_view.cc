// What the right camera's view says about an unseen place (volume_right_view.h).
#include "volume_right_view.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "pallet/stereo/image_noise.h"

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

bool RightView::FaceCentre(double t, const Eigen::Vector2d& centre_px,
                           Eigen::Vector3d* centre) const {
  // Where the line of sight through centre_px meets the cross-section.
  const Eigen::Vector3d direction = box_from_camera_ * cam_.Ray(centre_px.x(), centre_px.y());
  if (!(std::abs(direction.z()) > 1e-12)) return false;
  const double along = (t - origin_.z()) / direction.z();
  if (!(along > 0)) return false;
  *centre = origin_ + along * direction;
  return true;
}

bool RightView::RulesOut(double t, const Eigen::Vector2d& centre_px,
                         const Eigen::Vector2d& face_m) const {
  Eigen::Vector3d centre;
  if (!FaceCentre(t, centre_px, &centre)) return false;
  // The face's corners in the camera frame (bit 0: +x, bit 1: +y of the face), in front of it.
  FaceCorners corners;
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d corner(centre.x() + (c & 1 ? 0.5 : -0.5) * face_m.x(),
                                 centre.y() + (c & 2 ? 0.5 : -0.5) * face_m.y(), t);
    corners[c] = box_.camera_from_volume * corner;
    if (!(corners[c].z() > 0)) return false;
  }
  if (LandedRulesOut(corners)) return true;
  return photo_ && PhotoRulesOut(corners, face_m);
}

bool RightView::LandedRulesOut(const FaceCorners& corners) const {
  // Its corners in the right image (full size) and their disparities: a, b the corners at -x,
  // +x of the face; top, bottom those at -y, +y.
  std::array<double, 4> u{}, v{};
  double least_disparity = std::numeric_limits<double>::infinity();
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d& p = corners[c];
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

namespace {

// The mean squared difference of `a` over `ra` and `b` over the rectangle of ra's size at column
// bx (a multiple of 0.5: between two columns, their mean) on ra's rows, each less its mean, over
// every `stride`-th pixel of every `stride`-th row; infinity where b's rectangle leaves the image.
double PatchCost(const cv::Mat& a, const cv::Rect& ra, const cv::Mat& b, double bx, int stride) {
  const int x0 = static_cast<int>(std::floor(bx));
  const bool between = bx - x0 > 0.25;
  if (x0 < 0 || x0 + ra.width + (between ? 1 : 0) > b.cols) {
    return std::numeric_limits<double>::infinity();
  }
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int y = ra.y; y < ra.br().y; y += stride) {
    const float* pa = a.ptr<float>(y) + ra.x;
    const float* pb = b.ptr<float>(y) + x0;
    for (int x = 0; x < ra.width; x += stride) {
      const double other = between ? 0.5 * (pb[x] + pb[x + 1]) : pb[x];
      const double d = pa[x] - other;
      sum += d;
      sum2 += d * d;
      ++n;
    }
  }
  return (sum2 - sum * sum / n) / n;
}

// The noise's variance over `r` of `img`: from the median response of EstimateNoise's mask
// (NoiseMaskResponse) at the pixels whose 3 x 3 neighbourhood lies in r (texture raises it: an
// upper bound). Zero for a patch smaller than 3 x 3. (EstimateNoise itself bins its samples by
// 64 at least: a patch's few would sit at its quantisation floor.)
double PatchNoiseVariance(const cv::Mat& img, const cv::Rect& r) {
  std::vector<float> response;
  response.reserve(static_cast<size_t>(std::max(0, (r.width - 2) * (r.height - 2))));
  for (int y = r.y + 1; y + 1 < r.br().y; ++y) {
    const float* up = img.ptr<float>(y - 1);
    const float* mid = img.ptr<float>(y);
    const float* down = img.ptr<float>(y + 1);
    for (int x = r.x + 1; x + 1 < r.br().x; ++x) {
      response.push_back(std::abs(NoiseMaskResponse(up, mid, down, x)));
    }
  }
  if (response.empty()) return 0.0;
  const auto middle = response.begin() + static_cast<std::ptrdiff_t>(response.size() / 2);
  std::nth_element(response.begin(), middle, response.end());
  const double sigma = *middle / kNoiseMaskMedianPerSigma;
  return sigma * sigma;
}

}  // namespace

bool RightView::PhotoRulesOut(const FaceCorners& corners, const Eigen::Vector2d& face_m) const {
  const PhotoTest& p = *photo_;
  // The face's left image (the inner sides of its quad, less the edge) and the disparities its
  // points may have, from its front to depth_extent times its largest side behind it.
  std::array<double, 4> u{}, v{};
  double d_near = 0, d_far = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d behind =
      box_.camera_from_volume.linear() * Eigen::Vector3d(0, 0, p.depth_extent * face_m.maxCoeff());
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d& front = corners[c];
    const Eigen::Vector3d back = front + behind;
    if (!(back.z() > 0)) return false;
    const Eigen::Vector2d uv = cam_.Project(front);
    u[c] = uv.x();
    v[c] = uv.y();
    d_near = std::max({d_near, cam_.fb / front.z(), cam_.fb / back.z()});
    d_far = std::min({d_far, cam_.fb / front.z(), cam_.fb / back.z()});
  }
  // (The inner sides of the quad, whichever way round its corners lie.)
  const double x_lo = std::max(std::min(u[0], u[1]), std::min(u[2], u[3])) + p.edge_px;
  const double x_hi = std::min(std::max(u[0], u[1]), std::max(u[2], u[3])) - p.edge_px;
  const double y_lo = std::max(std::min(v[0], v[2]), std::min(v[1], v[3])) + p.edge_px;
  const double y_hi = std::min(std::max(v[0], v[2]), std::max(v[1], v[3])) - p.edge_px;
  // The pixels whose centres lie inside.
  const int c0 = static_cast<int>(std::ceil(x_lo));
  const int c1 = static_cast<int>(std::floor(x_hi));
  const int r0 = std::max(p.rows.start, static_cast<int>(std::ceil(y_lo)));
  const int r1 = std::min(p.rows.end - 1, static_cast<int>(std::floor(y_hi)));
  if (c0 < 0 || c1 >= p.left.cols || c1 < c0 || r1 < r0) return false;
  const cv::Rect patch(c0, r0, c1 - c0 + 1, r1 - r0 + 1);
  if (patch.area() < p.min_pixels) return false;
  // Disparities in half pixels.
  const int face_lo = static_cast<int>(std::floor(2 * (d_far - p.margin_px)));
  const int face_hi = static_cast<int>(std::ceil(2 * (d_near + p.margin_px)));
  // Neighbouring places at one depth often give the same patch (remembered where the key holds
  // it whole).
  const bool keyed = patch.x < 4096 && patch.y < 4096 && patch.width < 1024 &&
                     patch.height < 1024 && face_lo >= 0 && face_hi < 1024;
  if (!keyed) return photo_tests_++ < p.max_tests && PhotoJudge(patch, face_lo, face_hi);
  const uint64_t key =
      (static_cast<uint64_t>(patch.x) << 52) | (static_cast<uint64_t>(patch.y) << 40) |
      (static_cast<uint64_t>(patch.width) << 30) | (static_cast<uint64_t>(patch.height) << 20) |
      (static_cast<uint64_t>(face_lo) << 10) | static_cast<uint64_t>(face_hi);
  const auto known = photo_judged_.find(key);
  if (known != photo_judged_.end()) return known->second;
  if (photo_tests_ >= p.max_tests) return false;  // out of time: the place stands
  ++photo_tests_;
  const bool out = PhotoJudge(patch, face_lo, face_hi);
  photo_judged_.emplace(key, out);
  return out;
}

bool RightView::PhotoJudge(const cv::Rect& patch, int face_lo, int face_hi) const {
  const PhotoTest& p = *photo_;
  // Patches of kSampledFromPx or more each way are sampled every other pixel of every other row
  // (a quarter of the work; the ratio's spread follows the samples). A board's thin patch keeps
  // all its rows.
  constexpr int kSampledFromPx = 12;
  const int stride = std::min(patch.width, patch.height) >= kSampledFromPx ? 2 : 1;
  const int samples =
      ((patch.width + stride - 1) / stride) * ((patch.height + stride - 1) / stride);
  const double markedly = 1.0 + p.sigmas * std::sqrt(8.0 / samples);
  auto cost = [&](const cv::Mat& a, const cv::Rect& ra, const cv::Mat& b, int half_steps) {
    return PatchCost(a, ra, b, ra.x + half_steps / 2.0, stride);
  };
  // The best agreement at the face's disparities; where the face's right image leaves the image
  // at all of them, nothing is known of it.
  double face = std::numeric_limits<double>::infinity();
  for (int h = face_lo; h <= face_hi; ++h) face = std::min(face, cost(p.left, patch, p.right, -h));
  if (!std::isfinite(face)) return false;
  // What agreement is: the best match behind the face (the surface the line of sight lands on),
  // or the noise of both patches where nothing there matches better (measured on the left one:
  // texture raises it, never lowers it), whichever is less.
  const double noise = 2.0 * PatchNoiseVariance(p.left, patch);
  double floor = noise;
  const int least = std::max(0, static_cast<int>(std::floor(2 * p.min_disparity_px)));
  for (int h = least; h < face_lo; h += 2)
    floor = std::min(floor, cost(p.left, patch, p.right, -h));
  if (!(floor > 0)) return false;
  const double bar = markedly * floor;
  if (!(face > bar)) return false;
  // The right image where the face would be: no surface nearer than the face may match itself
  // there (its own image in the left lies further right) as well as the left patch matches its
  // surface, or it could hide the object from the right camera.
  const int most = static_cast<int>(std::ceil(2 * p.max_disparity_px));
  for (int h = face_lo & ~1; h <= face_hi; h += 2) {
    const cv::Rect right_patch = patch - cv::Point(h / 2, 0);
    if (right_patch.x < 0) return false;
    for (int g = face_hi + 1; g <= most; g += 2) {
      if (!(cost(p.right, right_patch, p.left, g) > bar)) return false;
    }
  }
  return true;
}

}  // namespace pallet::volume_internal
