// The rack beam's face plane: from the depth stage's valid disparities (RANSAC, a seed), and
// from both images' grey levels below the outline (the right image warped through the plane).
#include "beam_internal.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "../core/lanczos.h"

namespace pallet::beam_internal {
namespace {

bool PlaneThrough(const Sample& p, const Sample& q, const Sample& r, Eigen::Vector3d* abc) {
  Eigen::Matrix3d a;
  a << p.u, p.v, 1, q.u, q.v, 1, r.u, r.v, 1;
  const double area = std::abs((q.u - p.u) * (r.v - p.v) - (r.u - p.u) * (q.v - p.v));
  if (area < 50.0) return false;
  *abc = a.partialPivLu().solve(Eigen::Vector3d(p.d, q.d, r.d));
  return abc->allFinite();
}

// Least squares of d = a u + b v + c over the samples within `tolerance` of `abc`.
Eigen::Vector3d RefitPlane(const std::vector<Sample>& samples, const Eigen::Vector3d& abc,
                           double tolerance) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  const double u_ref = samples.empty() ? 0.0 : samples[0].u;
  const double v_ref = samples.empty() ? 0.0 : samples[0].v;
  for (const Sample& s : samples) {
    if (std::abs(s.d - PlaneAt(abc, s.u, s.v)) > tolerance) continue;
    const Eigen::Vector3d x(s.u - u_ref, s.v - v_ref, 1.0);
    ata += x * x.transpose();
    atb += x * s.d;
  }
  const Eigen::Vector3d centred = ata.ldlt().solve(atb);
  if (!centred.allFinite()) return abc;
  return {centred[0], centred[1], centred[2] - centred[0] * u_ref - centred[1] * v_ref};
}

// The right image at (x, v) along its row (Lanczos: a linear interpolation would draw the
// plane's disparities toward whole pixels), and its derivative in x (the central differences
// interpolated linearly: it only steers the fit).
bool SampleRight(const BeamFrame& f, double x, int v, double* value, double* slope) {
  const int x0 = static_cast<int>(std::floor(x));
  if (x0 < 2 || x0 + 3 >= f.photo_right.cols) return false;
  const float* raw = f.right.ptr<float>(v);
  if (std::max(raw[x0], raw[x0 + 1]) * f.scale >= f.saturated_grey) return false;
  const double t = x - x0;
  const float* row = f.photo_right.ptr<float>(v);
  *value = SampleRowLanczos3(f.photo_right, static_cast<float>(x), v) * f.scale;
  *slope = ((1 - t) * (row[x0 + 1] - row[x0 - 1]) + t * (row[x0 + 2] - row[x0])) * 0.5 * f.scale;
  return true;
}

}  // namespace

std::vector<Sample> ValidSamples(const BeamFrame& f) {
  std::vector<Sample> samples;
  samples.reserve(static_cast<size_t>(cv::countNonZero(f.valid)));
  for (int y = 0; y < f.roi.height; ++y) {
    const float* d = f.disparity.ptr<float>(y);
    const uint8_t* v = f.valid.ptr<uint8_t>(y);
    for (int x = 0; x < f.roi.width; ++x) {
      if (v[x]) {
        samples.push_back({static_cast<float>(f.roi.x + x), static_cast<float>(f.roi.y + y), d[x]});
      }
    }
  }
  return samples;
}

// RANSAC over the valid disparities for a plane facing the camera.
std::optional<Eigen::Vector3d> DepthStagePlane(const BeamOptions& o, const BeamFrame& f,
                                               const std::vector<Sample>& samples) {
  if (samples.size() < static_cast<size_t>(o.min_seed_pixels)) return std::nullopt;
  const double tan_tilt = std::tan(o.max_face_tilt_deg / kDegPerRad);
  std::mt19937 random(12345);
  std::uniform_int_distribution<size_t> pick(0, samples.size() - 1);
  const size_t stride = std::max<size_t>(1, samples.size() / 2000);  // the score's subsample
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  size_t best_count = 0;
  for (int i = 0; i < o.plane_ransac_iterations; ++i) {
    Eigen::Vector3d abc;
    if (!PlaneThrough(samples[pick(random)], samples[pick(random)], samples[pick(random)], &abc)) {
      continue;
    }
    const Eigen::Vector3d n = PlaneNormal(f.cam, abc);
    if (!(n.z() > 0) || std::abs(n.x()) > tan_tilt * n.z() || std::abs(n.y()) > tan_tilt * n.z()) {
      continue;
    }
    size_t inliers = 0;
    for (size_t s = 0; s < samples.size(); s += stride) {
      const Sample& p = samples[s];
      inliers += std::abs(p.d - PlaneAt(abc, p.u, p.v)) <= o.plane_inlier_px;
    }
    if (inliers > best_count) {
      best_count = inliers;
      best = abc;
    }
  }
  if (best_count * stride < static_cast<size_t>(o.min_seed_pixels)) return std::nullopt;
  for (int round = 0; round < 3; ++round) best = RefitPlane(samples, best, o.plane_inlier_px);
  return best;
}

// The pixels of a band below (or above) a line: rows from `from` to `to` px below it.
std::vector<cv::Point> BandPixels(const BeamFrame& f, const Line& line, double from, double to,
                                  int margin_px) {
  std::vector<cv::Point> pixels;
  const int u_begin = std::max(f.roi.x, margin_px);
  const int u_end = std::min(f.roi.x + f.roi.width, f.left.cols - margin_px);
  for (int u = u_begin; u < u_end; ++u) {
    const double top = line.At(u);
    const int v0 = std::max(f.rows.start, static_cast<int>(std::ceil(top + from)));
    const int v1 = std::min(f.rows.end - 1, static_cast<int>(std::floor(top + to)));
    for (int v = v0; v <= v1; ++v) {
      // Saturated pixels (and their neighbours in the row) carry no texture.
      const float* row = f.left.ptr<float>(v);
      const double brightest = std::max({row[u - 1], row[u], row[u + 1]}) * f.scale;
      if (brightest < f.saturated_grey) pixels.emplace_back(u, v);
    }
  }
  return pixels;
}

// The normalised cross-correlation of the pixels' horizontal grey-level steps (over two
// columns) with the right image's through the plane. Horizontal steps: structure that runs
// along the rows (shading that changes from row to row, a band's own edges) is the same at any
// disparity and must not pass for a match.
double PlaneZncc(const BeamFrame& f, const std::vector<cv::Point>& pixels,
                 const Eigen::Vector3d& abc, int step) {
  double sl = 0, sr = 0, sll = 0, srr = 0, slr = 0;
  int n = 0;
  for (size_t i = 0; i < pixels.size(); i += step) {
    const cv::Point& p = pixels[i];
    double value, r;
    if (!SampleRight(f, p.x - PlaneAt(abc, p.x, p.y), p.y, &value, &r)) continue;
    const float* row = f.photo_left.ptr<float>(p.y);
    const double l = (row[p.x + 1] - row[p.x - 1]) * 0.5 * f.scale;
    sl += l;
    sr += r;
    sll += l * l;
    srr += r * r;
    slr += l * r;
    ++n;
  }
  if (n < 16) return 0.0;
  const double vl = sll / n - (sl / n) * (sl / n), vr = srr / n - (sr / n) * (sr / n);
  const double cov = slr / n - (sl / n) * (sr / n);
  return vl > 1e-9 && vr > 1e-9 ? cov / std::sqrt(vl * vr) : 0.0;
}

double MedianPlaneZncc(const BeamFrame& f, const std::vector<cv::Point>& pixels,
                       const Eigen::Vector3d& abc, int segment_px) {
  if (pixels.empty() || segment_px < 1) return 0.0;
  int lo = pixels[0].x, hi = pixels[0].x;
  for (const cv::Point& p : pixels) {
    lo = std::min(lo, p.x);
    hi = std::max(hi, p.x);
  }
  std::vector<std::vector<cv::Point>> runs(static_cast<size_t>((hi - lo) / segment_px + 1));
  for (const cv::Point& p : pixels) runs[static_cast<size_t>((p.x - lo) / segment_px)].push_back(p);
  std::vector<double> agreement;
  for (const std::vector<cv::Point>& run : runs) {
    if (run.size() >= 16) agreement.push_back(PlaneZncc(f, run, abc));
  }
  if (agreement.empty()) return 0.0;
  const auto middle = agreement.begin() + static_cast<std::ptrdiff_t>(agreement.size() / 2);
  std::nth_element(agreement.begin(), middle, agreement.end());
  return *middle;
}

// Gauss-Newton on the band's grey levels: L(u, v) = gain R(u - d(u, v), v) + offset, with Huber
// weights; the covariance of (a, b, c) cluster-robust over tiles.
PhotometricPlane AlignPlane(const BeamOptions& o, const BeamFrame& f,
                            const std::vector<cv::Point>& pixels, const Eigen::Vector3d& seed) {
  PhotometricPlane out;
  const double u_ref = f.roi.x + f.roi.width / 2.0, v_ref = f.roi.y + f.roi.height / 2.0;
  // Centred: d = a (u - u_ref) + b (v - v_ref) + c'.
  Eigen::Matrix<double, 5, 1> p;
  p << seed[0], seed[1], PlaneAt(seed, u_ref, v_ref), 1.0, 0.0;
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  double huber = 1e9;
  double noise_variance = 1.0;  // of the residuals, grey^2 (robust)
  Mat5 jtj = Mat5::Zero();
  std::vector<Vec5> tiles;
  // The face's pitch from the prior: b = -d tan(pitch) / fy, the disparity d at the band.
  auto prior_b = [&](double d) { return -d * std::tan(o.face_pitch_deg / kDegPerRad) / f.cam.fy; };
  auto prior_information = [&](double d) {
    const double sigma_b =
        std::max(1e-12, d * std::tan(o.face_pitch_sigma_deg / kDegPerRad) / f.cam.fy);
    return 1.0 / (sigma_b * sigma_b);
  };
  for (int iteration = 0; iteration <= o.max_align_iterations; ++iteration) {
    jtj.setZero();
    Vec5 jtr = Vec5::Zero();
    std::vector<double> residuals;
    residuals.reserve(pixels.size());
    const bool last = iteration == o.max_align_iterations;
    const int tile_columns = f.roi.width / o.tile_px + 2;
    if (last) {
      tiles.assign(static_cast<size_t>(tile_columns * (f.roi.height / o.tile_px + 2)),
                   Vec5::Zero());
    }
    // Every other pixel until the last pass, which takes them all (and the covariance).
    const size_t stride = last ? 1 : 2;
    for (size_t index = 0; index < pixels.size(); index += stride) {
      const cv::Point& q = pixels[index];
      const double du = q.x - u_ref, dv = q.y - v_ref;
      const double d = p[0] * du + p[1] * dv + p[2];
      double r_value, r_slope;
      if (!SampleRight(f, q.x - d, q.y, &r_value, &r_slope)) continue;
      const double l = f.photo_left.at<float>(q.y, q.x) * f.scale;
      const double e = l - (p[3] * r_value + p[4]);
      residuals.push_back(std::abs(e));
      const double w = std::abs(e) <= huber ? 1.0 : huber / std::abs(e);
      Vec5 j;
      j << p[3] * r_slope * du, p[3] * r_slope * dv, p[3] * r_slope, -r_value, -1.0;
      jtj += w * j * j.transpose();
      jtr += w * j * e;
      if (last) {
        const int t = ((q.y - f.roi.y) / o.tile_px) * tile_columns + (q.x - f.roi.x) / o.tile_px;
        if (t >= 0 && t < static_cast<int>(tiles.size()))
          tiles[static_cast<size_t>(t)] += w * j * e;
      }
    }
    if (residuals.size() < 64) return out;
    // The residuals' robust sigma (their median / 0.6745); Huber at 1.5 x it.
    std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
    const double sigma = std::max(1e-3, residuals[residuals.size() / 2] / 0.6745);
    huber = 1.5 * sigma;
    noise_variance = sigma * sigma;
    if (last) break;
    // j = de/dp: the Gauss-Newton step on the data (in units of their noise) and the pitch's
    // prior on b.
    Mat5 h = jtj / noise_variance;
    Vec5 g = jtr / noise_variance;
    h(1, 1) += prior_information(p[2]);
    g[1] += prior_information(p[2]) * (p[1] - prior_b(p[2]));
    const Vec5 step = h.ldlt().solve(g);
    if (!step.allFinite()) return out;
    p -= step;
    // Converged when no pixel of the window moves by a thousandth of a pixel.
    if (std::abs(step[2]) + std::abs(step[0]) * f.roi.width + std::abs(step[1]) * f.roi.height <
            1e-3 &&
        iteration + 2 < o.max_align_iterations) {
      iteration = o.max_align_iterations - 1;  // converged: one more pass for the covariance
    }
  }
  // The sandwich: the data's information in noise units with the prior's, the data's spread
  // cluster-robust over the tiles, the prior's as it is.
  Mat5 h = jtj / noise_variance;
  h(1, 1) += prior_information(p[2]);
  Mat5 meat = Mat5::Zero();
  for (const Vec5& t : tiles) meat += t * t.transpose();
  const double clusters = static_cast<double>(tiles.size());
  meat *= (clusters > 1 ? clusters / (clusters - 1) : 1.0) / (noise_variance * noise_variance);
  meat(1, 1) += prior_information(p[2]);
  const Mat5 bread = h.inverse();
  const Mat5 cov = bread * meat * bread;
  Eigen::Matrix3d to_abc;  // (a, b, c') to (a, b, c): c = c' - a u_ref - b v_ref
  to_abc << 1, 0, 0, 0, 1, 0, -u_ref, -v_ref, 1;
  out.abc = Eigen::Vector3d(p[0], p[1], p[2] - p[0] * u_ref - p[1] * v_ref);
  out.covariance = to_abc * cov.topLeftCorner<3, 3>() * to_abc.transpose();
  out.zncc = PlaneZncc(f, pixels, out.abc);
  return out;
}

// A seed for the band's plane without the depth stage's: the best agreement over the window's
// disparities (half pixels) and yaws up to max_face_tilt_deg (the band subsampled).
Eigen::Vector3d SweepSeed(const BeamOptions& o, const BeamFrame& f,
                          const std::vector<cv::Point>& pixels, double min_d, double max_d) {
  const double u_mid = f.roi.x + f.roi.width / 2.0;
  const double d_mid = (min_d + max_d) / 2;
  // A yaw y turns the disparity along the image by about -d tan(y) / f per pixel.
  const double max_a = d_mid * std::tan(o.max_face_tilt_deg / kDegPerRad) / f.cam.f;
  const int step = std::max<int>(1, static_cast<int>(pixels.size() / 3000));
  Eigen::Vector3d best(0, 0, d_mid);
  double best_score = -2;
  for (int ia = -3; ia <= 3; ++ia) {
    const double a = max_a * ia / 3.0;
    for (double d = min_d; d <= max_d; d += 0.5) {
      const Eigen::Vector3d abc(a, 0.0, d - a * u_mid);
      const double score = PlaneZncc(f, pixels, abc, step);
      if (score > best_score) {
        best_score = score;
        best = abc;
      }
    }
  }
  return best;
}

}  // namespace pallet::beam_internal
