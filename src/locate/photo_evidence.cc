// The images through a plane: whether a window of the left image agrees with the right image at
// a plane's disparity (the template's photo-consistency, the refinement's edge sides, the
// detection from edges), and what a pocket's core shows of its void (depth-stage points seen
// through the face, the images' verdict, its brightness).
#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include "../core/window_agreement.h"
#include "locate_internal.h"

namespace pallet::locate {
namespace {

// The left window around (u, v) against the right image at disparity d: both windows' variances
// and their covariance on the 8-bit scale, and the left window's mean there; false when a window
// reaches beyond the images or the rows read.
struct WindowPair {
  float var_l = 0, var_r = 0, cov = 0, mean_l = 0;
  float Zncc() const { return internal::Zncc(var_l, var_r, cov); }
};

bool CompareWindows(const PhotoEvidence& photo, int u, int v, double d, WindowPair* out) {
  const int r = photo.window_px / 2;
  if (!(d >= 0.0 && d < photo.right.cols) || v - r < photo.rows.start || v + r >= photo.rows.end ||
      u - r < 0 || u + r >= photo.left.cols) {
    return false;
  }
  const int shift = static_cast<int>(std::floor(d));
  const float w = static_cast<float>(d - shift);
  // R(u - d) = (1 - w) R(u - shift) + w R(u - shift - 1)
  if (u - r - shift - 1 < 0 || u + r - shift >= photo.right.cols) return false;
  float sum_l = 0, sum_r = 0, sum_ll = 0, sum_rr = 0, sum_lr = 0;
  for (int y = v - r; y <= v + r; ++y) {
    const float* l = photo.left.ptr<float>(y);
    const float* rr = photo.right.ptr<float>(y);
    for (int x = u - r; x <= u + r; ++x) {
      const float lv = l[x];
      const float rv = (1.0f - w) * rr[x - shift] + w * rr[x - shift - 1];
      sum_l += lv;
      sum_r += rv;
      sum_ll += lv * lv;
      sum_rr += rv * rv;
      sum_lr += lv * rv;
    }
  }
  const float n = static_cast<float>((2 * r + 1) * (2 * r + 1));
  const float scale2 = static_cast<float>(photo.scale * photo.scale);
  const float mean_l = sum_l / n, mean_r = sum_r / n;
  out->var_l = (sum_ll / n - mean_l * mean_l) * scale2;
  out->var_r = (sum_rr / n - mean_r * mean_r) * scale2;
  out->cov = (sum_lr / n - mean_l * mean_r) * scale2;
  out->mean_l = mean_l * static_cast<float>(photo.scale);
  return true;
}

// Far enough along the row from the plane's disparity that the right image shows other texture
// (wood grain along the row stays alike over a few pixels).
constexpr double kUnrelatedOffsetPx = 12.0;

}  // namespace

PhotoVerdict JudgePhoto(const PhotoEvidence& photo, int u, int v, double d,
                        double min_signal_ratio) {
  WindowPair pair;
  if (!CompareWindows(photo, u, v, d, &pair)) return PhotoVerdict::kUnknown;
  const float s2 = photo.noise.At(pair.mean_l);
  const float min_signal =
      static_cast<float>(min_signal_ratio > 0 ? min_signal_ratio : photo.min_signal_ratio) * s2;
  // A flat window (or NaN) has nothing to judge by.
  if (!(pair.var_l >= min_signal) || !(pair.var_r >= min_signal)) return PhotoVerdict::kUnknown;
  if (pair.Zncc() >= static_cast<float>(photo.min_zncc)) return PhotoVerdict::kAgrees;
  // The residual of a correct match holds both images' noise: twice the variance.
  const float max_residual = static_cast<float>(2.0 * photo.max_residual_ratio) * s2;
  return pair.cov > 0.0f &&
                 internal::UnexplainedVariance(pair.var_l, pair.var_r, pair.cov) <= max_residual
             ? PhotoVerdict::kAgrees
             : PhotoVerdict::kDisagrees;
}

PhotoVerdict JudgeVoid(const PhotoEvidence& photo, int u, int v, double d, const VoidTest& test) {
  WindowPair at, before, after;
  if (!CompareWindows(photo, u, v, d, &at) ||
      !CompareWindows(photo, u, v, d - test.uniqueness_px, &before) ||
      !CompareWindows(photo, u, v, d + test.uniqueness_px, &after)) {
    return PhotoVerdict::kUnknown;
  }
  const float min_signal = static_cast<float>(test.min_signal_ratio) * photo.noise.At(at.mean_l);
  if (!(at.var_l >= min_signal) || !(at.var_r >= min_signal)) return PhotoVerdict::kUnknown;
  const float zncc = at.Zncc();
  if (!std::isfinite(zncc)) return PhotoVerdict::kUnknown;
  if (zncc < static_cast<float>(test.max_void_zncc)) return PhotoVerdict::kDisagrees;
  const float others =
      std::max(before.var_r > 0 ? before.Zncc() : -1.0f, after.var_r > 0 ? after.Zncc() : -1.0f);
  if (zncc >= static_cast<float>(photo.min_zncc) &&
      zncc - others >= static_cast<float>(test.uniqueness)) {
    return PhotoVerdict::kAgrees;
  }
  return PhotoVerdict::kUnknown;  // agrees, but also elsewhere along the row
}

void ForEachFacePixel(const Camera& camera, const Pose& pose, const FaceRect& rect, int step,
                      const std::function<void(int u, int v, double along)>& visit) {
  if (rect.Width() <= 0 || rect.Height() <= 0) return;
  const Eigen::Vector3d n = pose.linear().col(2);
  const double distance = n.dot(pose.translation());
  const Pose pallet_from_camera = pose.inverse();
  double u_lo = 1e9, u_hi = -1e9, v_lo = 1e9, v_hi = -1e9;
  for (const auto& corner :
       {Eigen::Vector2d(rect.x_min, rect.y_min), Eigen::Vector2d(rect.x_max, rect.y_min),
        Eigen::Vector2d(rect.x_min, rect.y_max), Eigen::Vector2d(rect.x_max, rect.y_max)}) {
    const Eigen::Vector3d p = pose * Eigen::Vector3d(corner.x(), corner.y(), 0.0);
    if (p.z() <= 0) return;
    const Eigen::Vector2d uv = camera.Project(p);
    u_lo = std::min(u_lo, uv.x());
    u_hi = std::max(u_hi, uv.x());
    v_lo = std::min(v_lo, uv.y());
    v_hi = std::max(v_hi, uv.y());
  }
  step = std::max(1, step);
  for (int v = static_cast<int>(std::ceil(v_lo)); v <= static_cast<int>(v_hi); v += step) {
    for (int u = static_cast<int>(std::ceil(u_lo)); u <= static_cast<int>(u_hi); u += step) {
      const Eigen::Vector3d ray = camera.Ray(u, v);
      const double along = n.dot(ray);
      if (along <= 1e-6) continue;
      const Eigen::Vector3d on_face = pallet_from_camera * (ray * (distance / along));
      if (rect.Contains(on_face.x(), on_face.y())) visit(u, v, along);
    }
  }
}

double MeanGrey(const Camera& camera, const PhotoEvidence& photo, const Pose& pose,
                const std::vector<FaceRect>& rects, double inset_m, int step) {
  double sum = 0.0;
  int count = 0;
  for (const FaceRect& rect : rects) {
    ForEachFacePixel(camera, pose, rect.Inset(inset_m), step, [&](int u, int v, double) {
      if (u < 0 || u >= photo.left.cols || v < photo.rows.start || v >= photo.rows.end) return;
      sum += photo.left.at<float>(v, u) * photo.scale;
      ++count;
    });
  }
  return count > 0 ? sum / count : 0.0;
}

PlaneResidual ResidualThroughPlane(const Camera& camera, const PhotoEvidence& photo,
                                   const Pose& pose, const FaceRect& rect, double inset_m, int step,
                                   double tolerance_px) {
  const double distance = pose.linear().col(2).dot(pose.translation());
  if (!(distance > 0)) return {};
  // The samples and the plane's disparity at each, then the residual at each offset.
  struct Sample {
    int u, v;
    double d;
  };
  std::vector<Sample> samples;
  ForEachFacePixel(camera, pose, rect.Inset(inset_m), step, [&](int u, int v, double along) {
    if (v < photo.rows.start || v >= photo.rows.end || u < 0 || u >= photo.left.cols) return;
    samples.push_back({u, v, camera.fb * along / distance});
  });
  const float scale = static_cast<float>(photo.scale);
  auto at_offset = [&](double offset) {
    PlaneResidual out;
    for (const Sample& s : samples) {
      const double x = s.u - (s.d + offset);
      if (!(x >= 0 && x < photo.right.cols - 1)) continue;
      const int x0 = static_cast<int>(std::floor(x));
      const float w = static_cast<float>(x - x0);
      const float* r = photo.right.ptr<float>(s.v);
      const float left = photo.left.at<float>(s.v, s.u) * scale;
      const float right = ((1 - w) * r[x0] + w * r[x0 + 1]) * scale;
      const float diff = left - right;
      out.squared += diff * diff;
      // The interpolated right value carries (1 - w)^2 + w^2 of one pixel's noise.
      out.expected += photo.noise.At(left) + ((1 - w) * (1 - w) + w * w) * photo.noise.At(right);
      ++out.samples;
    }
    return out;
  };
  PlaneResidual best = at_offset(0.0);
  const int offsets = static_cast<int>(std::floor(std::max(0.0, tolerance_px) / 0.5));
  for (int k = 1; k <= offsets; ++k) {
    for (const double offset : {-0.5 * k, 0.5 * k}) {
      const PlaneResidual r = at_offset(offset);
      if (r.samples > 0 && r.Ratio() < best.Ratio()) best = r;
    }
  }
  // The same pixels against unrelated ones of the right image: the texture's own difference.
  for (const double offset : {-kUnrelatedOffsetPx, kUnrelatedOffsetPx}) {
    const PlaneResidual r = at_offset(offset);
    best.unrelated_squared += r.squared;
    best.unrelated_expected += r.expected;
  }
  return best;
}

bool OffPlane(const PocketProbeOptions& o, const PlaneResidual& r, double reference_ratio) {
  return r.samples > 0 && r.Ratio() >= o.void_min_residual_ratio * std::max(1.0, reference_ratio) &&
         r.ShareOfUnrelated() >= o.min_unrelated_share;
}

PocketVoid ExaminePocket(const PocketProbeOptions& o, const FaceTemplateOptions& t,
                         double on_plane_mm, const Camera& camera, const OrganizedCloud& cloud,
                         const PhotoEvidence* photo, const VoidTest& test, const Pose& pose,
                         const FaceRect& pocket) {
  PocketVoid out;
  const Eigen::Vector3d n = pose.linear().col(2);
  const double distance = n.dot(pose.translation());
  const double void_m = t.void_depth_mm / 1000.0, on_m = on_plane_mm / 1000.0;
  const cv::Rect roi = cloud.roi_px;
  double grey = 0.0;
  int grey_count = 0;
  ForEachFacePixel(
      camera, pose, pocket.Inset(t.pocket_inset_mm / 1000.0), o.void_sample_px,
      [&](int u, int v, double along) {
        ++out.samples;
        if (photo != nullptr && u >= 0 && u < photo->left.cols && v >= photo->rows.start &&
            v < photo->rows.end) {
          grey += photo->left.at<float>(v, u) * photo->scale;
          ++grey_count;
        }
        const int x = u - roi.x, y = v - roi.y;
        if (x >= 0 && y >= 0 && x < roi.width && y < roi.height && cloud.valid.at<uint8_t>(y, x)) {
          const cv::Vec3f& q = cloud.points_m.at<cv::Vec3f>(y, x);
          const double h = n.dot(Eigen::Vector3d(q[0], q[1], q[2])) - distance;
          if (h >= void_m) {
            ++out.through;
          } else if (std::abs(h) <= on_m) {
            ++out.on_plane;
          }
          return;
        }
        if (photo == nullptr) return;
        switch (JudgeVoid(*photo, u, v, camera.fb * along / distance, test)) {
          case PhotoVerdict::kDisagrees:
            ++out.photo_off;
            break;
          case PhotoVerdict::kAgrees:
            ++out.photo_on;
            break;
          case PhotoVerdict::kUnknown:
            break;
        }
      });
  out.mean_grey = grey_count > 0 ? grey / grey_count : 0.0;
  if (photo != nullptr) {
    out.residual = ResidualThroughPlane(camera, *photo, pose, pocket, t.pocket_inset_mm / 1000.0,
                                        o.void_sample_px, o.residual_tolerance_px);
  }
  return out;
}

bool PhotoConsistent(const PhotoEvidence& photo, int u, int v, double d) {
  return JudgePhoto(photo, u, v, d) == PhotoVerdict::kAgrees;
}

}  // namespace pallet::locate
