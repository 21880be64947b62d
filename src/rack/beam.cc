// The rack's front beam: its outline found as the strongest near-horizontal step in the left
// image with the beam's face below it, the face plane fitted to the grey levels of the band below
// the outline (the right image warped through the plane), the two joined in 3D.
#include "pallet/rack/beam.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "../core/lanczos.h"
#include "../core/rectified_camera.h"
#include "../core/require.h"

namespace pallet {

void BeamOptions::Check() const {
  const char* kBeam = "beam: ";
  Require(expected_edge_m.allFinite() && expected_edge_m.z() > 0, kBeam,
          "expected_edge_m must be finite and in front of the camera");
  Require(search_vertical_mm >= 0 && search_depth_mm > 0 && half_width_mm > 0 && face_band_mm > 0,
          kBeam,
          "search_vertical_mm must be >= 0, search_depth_mm, half_width_mm and face_band_mm > 0");
  Require(expected_edge_m.z() - search_depth_mm / 1000.0 > 0.1, kBeam,
          "the search reaches closer than 100 mm to the camera (expected_edge_m.z() - "
          "search_depth_mm)");
  Require(max_outline_slope_deg >= 0 && max_outline_slope_deg <= 20, kBeam,
          "max_outline_slope_deg must be in [0, 20]");
  Require(min_edge_step_grey > 0 && outline_min_step_share > 0 && outline_min_step_share <= 1,
          kBeam, "min_edge_step_grey must be > 0 and outline_min_step_share in (0, 1]");
  Require(max_outline_candidates >= 1 && max_outline_candidates <= 64, kBeam,
          "max_outline_candidates must be in [1, 64]");
  Require(edge_search_px >= 1 && edge_search_px <= 16 && edge_outlier_px > 0, kBeam,
          "edge_search_px must be in [1, 16] and edge_outlier_px > 0");
  Require(min_edge_column_share > 0 && min_edge_column_share <= 1, kBeam,
          "min_edge_column_share must be in (0, 1]");
  Require(plane_inlier_px > 0 && plane_ransac_iterations >= 1 && min_seed_pixels >= 3, kBeam,
          "plane_inlier_px must be > 0, plane_ransac_iterations >= 1, min_seed_pixels >= 3");
  Require(max_face_tilt_deg > 0 && max_face_tilt_deg < 60, kBeam,
          "max_face_tilt_deg must be in (0, 60)");
  Require(min_band_zncc > 0 && min_band_zncc < 1 && peak_offset_px > 0 && peak_share > 0 &&
              peak_share <= 1 && below_share > 0 && below_share <= 1 && above_share > 0 &&
              above_share <= 1,
          kBeam,
          "min_band_zncc must be in (0, 1), peak_offset_px > 0, peak_share, below_share and "
          "above_share in (0, 1]");
  Require(std::isfinite(face_pitch_deg) && std::abs(face_pitch_deg) < 30 &&
              face_pitch_sigma_deg > 0 && face_pitch_sigma_deg < 30,
          kBeam, "face_pitch_deg must be within +-30 and face_pitch_sigma_deg in (0, 30)");
  Require(outline_strip_px >= 2 && max_align_iterations >= 1, kBeam,
          "outline_strip_px must be >= 2 and max_align_iterations >= 1");
  Require(min_measured_share_for_no_rack > 0 && min_measured_share_for_no_rack <= 1, kBeam,
          "min_measured_share_for_no_rack must be in (0, 1]");
  Require(beam_depth_mm >= 0 && beam_depth_sigma_mm >= 0, kBeam,
          "beam_depth_mm and beam_depth_sigma_mm must be >= 0");
  Require(tile_px >= 1 && edge_run_px >= 1, kBeam, "tile_px and edge_run_px must be >= 1");
  Require(top_gap_tolerance_px > 0 && edge_position_sigma_px >= 0, kBeam,
          "top_gap_tolerance_px must be > 0 and edge_position_sigma_px >= 0");
  Require(smoothing_sigma_px > 0 && smoothing_sigma_px <= 5, kBeam,
          "smoothing_sigma_px must be in (0, 5]");
  Require(max_height_sigma_mm > 0 && max_depth_sigma_mm > 0 && max_yaw_sigma_deg > 0, kBeam,
          "the sigma limits must be > 0");
  stereo.Check();
}

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

using Camera = RectifiedCamera;

// A plane in disparity, d = a u + b v + c (u, v in the rectified image), and its 3D normal:
// f B = a f X + b fy Y + (a cx + b cy + c) Z.
Eigen::Vector3d PlaneNormal(const Camera& cam, const Eigen::Vector3d& abc) {
  return {abc[0] * cam.f, abc[1] * cam.fy, abc[0] * cam.cx + abc[1] * cam.cy + abc[2]};
}

double PlaneAt(const Eigen::Vector3d& abc, double u, double v) {
  return abc[0] * u + abc[1] * v + abc[2];
}

// A line of the image, v = m u + k.
struct Line {
  double m = 0, k = 0;
  double At(double u) const { return m * u + k; }
};

// What one frame gives the stages: the rectified images (CV_32F, full size, rows `rows` filled,
// grey levels times `scale` on the 8-bit scale), the window and the depth stage's disparities.
struct BeamFrame {
  const Camera& cam;
  cv::Rect roi;
  const cv::Mat& left;
  const cv::Mat& right;
  cv::Range rows;
  double scale = 1.0;
  const cv::Mat& disparity;  // roi size
  const cv::Mat& valid;
  // The images the face plane is fitted on: smoothed, so that the fit follows the face's
  // texture and not the sensor's noise (whose steps would pass for information).
  const cv::Mat& photo_left;
  const cv::Mat& photo_right;
};

// The beam's frame and the figures reported, from the face plane (a, b, c) and the outline's
// image line v = m u + k, with the edge's origin where it crosses x = origin_x. The outline is
// the top's rear edge, `top_depth_m` behind the face (0 where the camera does not look down on
// the top): the front edge lies that far nearer along the face's normal.
struct BeamGeometry {
  bool ok = false;
  Pose camera_from_beam = Pose::Identity();
  Eigen::Vector4d figures = Eigen::Vector4d::Zero();  // y, z (m), yaw, roll (rad)
};

BeamGeometry Geometry(const Camera& cam, const Eigen::Matrix<double, 5, 1>& theta, double u0,
                      double u1, double origin_x, double top_depth_m) {
  BeamGeometry g;
  const Eigen::Vector3d n = PlaneNormal(cam, theta.head<3>());
  const Eigen::Vector3d unit = n.normalized();
  const double offset = cam.fb / n.norm() + top_depth_m;  // unit . P of the outline's plane
  auto on_plane = [&](double u) {
    const Eigen::Vector3d ray = cam.Ray(u, theta[3] * u + theta[4]);
    return Eigen::Vector3d(ray * (offset / unit.dot(ray)) - unit * top_depth_m);
  };
  const Eigen::Vector3d p0 = on_plane(u0), p1 = on_plane(u1);
  Eigen::Vector3d x = p1 - p0;
  if (!(x.norm() > 1e-9) || !(n.z() > 0) || !(std::abs(x.x()) > 1e-9)) return g;
  x.normalize();
  const Eigen::Vector3d origin = p0 + x * ((origin_x - p0.x()) / x.x());
  Eigen::Vector3d z = n.normalized();
  z = (z - z.dot(x) * x).normalized();
  const Eigen::Vector3d y = z.cross(x);
  g.camera_from_beam.linear().col(0) = x;
  g.camera_from_beam.linear().col(1) = y;
  g.camera_from_beam.linear().col(2) = z;
  g.camera_from_beam.translation() = origin;
  const YawPitchRoll angles = YawPitchRollFromRotation(g.camera_from_beam.linear());
  g.figures << origin.y(), origin.z(), angles.yaw_deg / kDegPerRad, angles.roll_deg / kDegPerRad;
  g.ok = origin.allFinite() && g.camera_from_beam.linear().allFinite();
  return g;
}

// The cluster-robust covariance of a least-squares fit (errors correlated within a cluster,
// independent between clusters): (X'X)^-1 (sum_c g_c g_c') (X'X)^-1 G / (G - 1), g_c the sum of
// x e over the cluster.
template <int N>
Eigen::Matrix<double, N, N> ClusterCovariance(const Eigen::Matrix<double, N, N>& xtx,
                                              const std::vector<Eigen::Matrix<double, N, 1>>& g) {
  Eigen::Matrix<double, N, N> meat = Eigen::Matrix<double, N, N>::Zero();
  for (const auto& c : g) meat += c * c.transpose();
  const Eigen::Matrix<double, N, N> bread = xtx.inverse();
  const double clusters = static_cast<double>(g.size());
  const double correction = clusters > 1 ? clusters / (clusters - 1) : 1.0;
  return bread * meat * bread * correction;
}

// --- The depth stage's plane, a seed for the photometric fit ---------------------------------

struct Sample {
  float u, v, d;
};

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

// RANSAC over the valid disparities for a plane facing the camera; its pixels in *count.
std::optional<Eigen::Vector3d> DepthStagePlane(const BeamOptions& o, const BeamFrame& f,
                                               const std::vector<Sample>& samples, int* count) {
  *count = 0;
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
  for (const Sample& p : samples)
    *count += std::abs(p.d - PlaneAt(best, p.u, p.v)) <= o.plane_inlier_px;
  return best;
}

// --- The outline ------------------------------------------------------------------------------

// The vertical step in grey at (u, v): two rows apart, three columns averaged, 8-bit scale.
double StepAt(const BeamFrame& f, int u, int v) {
  const float* above = f.left.ptr<float>(v - 1);
  const float* below = f.left.ptr<float>(v + 1);
  return (below[u - 1] + below[u] + below[u + 1] - above[u - 1] - above[u] - above[u + 1]) *
         (f.scale / 3.0);
}

struct Candidate {
  Line line;
  double mean_step = 0;  // signed: > 0 brighter below
};

// Lines across the window by their mean step, the strongest per row and polarity, kept where
// they are local peaks strong enough; top to bottom.
std::vector<Candidate> OutlineCandidates(const BeamOptions& o, const BeamFrame& f) {
  const cv::Rect& roi = f.roi;
  const int v_begin = std::max(roi.y, f.rows.start + 1);
  const int v_end = std::min(roi.y + roi.height, f.rows.end - 1);
  const int u_begin = std::max(roi.x, 1), u_end = std::min(roi.x + roi.width, f.left.cols - 1);
  std::vector<Candidate> found;
  if (v_end - v_begin < 3 || u_end - u_begin < 16) return found;
  // The steps of the window, every fourth column.
  constexpr int kColumnStep = 4;
  const int columns = (u_end - u_begin + kColumnStep - 1) / kColumnStep;
  cv::Mat steps(v_end - v_begin, columns, CV_32F);
  for (int v = v_begin; v < v_end; ++v) {
    float* row = steps.ptr<float>(v - v_begin);
    for (int c = 0; c < columns; ++c) {
      row[c] = static_cast<float>(StepAt(f, u_begin + kColumnStep * c, v));
    }
  }
  const double u_mid = (u_begin + u_end) / 2.0;
  const double half_span = (u_end - u_begin) / 2.0;
  const int max_shift =
      static_cast<int>(std::ceil(std::tan(o.max_outline_slope_deg / kDegPerRad) * half_span));
  const int rows = v_end - v_begin;
  // Per row (the line's height at the middle) and polarity, the best slope.
  std::vector<Candidate> best(static_cast<size_t>(2 * rows));
  for (int shift = -max_shift; shift <= max_shift; ++shift) {
    const double m = half_span > 0 ? shift / half_span : 0.0;
    for (int r = 0; r < rows; ++r) {
      double sum = 0;
      int n = 0;
      for (int c = 0; c < columns; ++c) {
        const double u = u_begin + kColumnStep * c;
        const int y = static_cast<int>(std::lround(r + m * (u - u_mid)));
        if (y < 0 || y >= rows) continue;
        sum += steps.at<float>(y, c);
        ++n;
      }
      if (n < columns / 2) continue;
      const double mean = sum / n;
      Candidate& slot = best[static_cast<size_t>(2 * r + (mean > 0 ? 0 : 1))];
      if (std::abs(mean) > std::abs(slot.mean_step)) {
        slot.line = Line{m, v_begin + r - m * u_mid};
        slot.mean_step = mean;
      }
    }
  }
  double strongest = 0;
  for (const Candidate& c : best) strongest = std::max(strongest, std::abs(c.mean_step));
  const double least = std::max(o.min_edge_step_grey, o.outline_min_step_share * strongest);
  for (int r = 0; r < rows; ++r) {
    for (int p = 0; p < 2; ++p) {
      const double here = std::abs(best[2 * r + p].mean_step);
      if (here < least) continue;
      // The strongest within kSuppressRows rows either way (an edge's flanks are not edges).
      constexpr int kSuppressRows = 2;
      bool peak = true;
      for (int k = -kSuppressRows; k <= kSuppressRows && peak; ++k) {
        if (k == 0 || r + k < 0 || r + k >= rows) continue;
        const double other = std::abs(best[2 * (r + k) + p].mean_step);
        peak = k < 0 ? here >= other : here > other;
      }
      if (peak) found.push_back(best[2 * r + p]);
    }
  }
  std::sort(found.begin(), found.end(), [&](const Candidate& a, const Candidate& b) {
    return a.line.At(u_mid) < b.line.At(u_mid);
  });
  if (found.size() > static_cast<size_t>(o.max_outline_candidates)) {
    // The strongest ones, still top to bottom.
    std::vector<Candidate> strong = found;
    std::nth_element(strong.begin(), strong.begin() + o.max_outline_candidates - 1, strong.end(),
                     [](const Candidate& a, const Candidate& b) {
                       return std::abs(a.mean_step) > std::abs(b.mean_step);
                     });
    const double cut = std::abs(strong[o.max_outline_candidates - 1].mean_step);
    std::vector<Candidate> kept;
    for (const Candidate& c : found) {
      if (std::abs(c.mean_step) >= cut &&
          kept.size() < static_cast<size_t>(o.max_outline_candidates))
        kept.push_back(c);
    }
    found = kept;
  }
  return found;
}

// --- The photometric face plane -----------------------------------------------------------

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
    for (int v = v0; v <= v1; ++v) pixels.emplace_back(u, v);
  }
  return pixels;
}

// The right image at (x, v) along its row (Lanczos: a linear interpolation would draw the
// plane's disparities toward whole pixels), and its derivative in x (the central differences
// interpolated linearly: it only steers the fit).
bool SampleRight(const BeamFrame& f, double x, int v, double* value, double* slope) {
  const int x0 = static_cast<int>(std::floor(x));
  if (x0 < 2 || x0 + 3 >= f.photo_right.cols) return false;
  const double t = x - x0;
  const float* row = f.photo_right.ptr<float>(v);
  *value = SampleRowLanczos3(f.photo_right, static_cast<float>(x), v) * f.scale;
  *slope = ((1 - t) * (row[x0 + 1] - row[x0 - 1]) + t * (row[x0 + 2] - row[x0])) * 0.5 * f.scale;
  return true;
}

// The normalised cross-correlation of the pixels' horizontal grey-level steps (over two
// columns) with the right image's through the plane. Horizontal steps: structure that runs
// along the rows (shading that changes from row to row, a band's own edges) is the same at any
// disparity and must not pass for a match.
double PlaneZncc(const BeamFrame& f, const std::vector<cv::Point>& pixels,
                 const Eigen::Vector3d& abc, int step = 1) {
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

struct PhotometricPlane {
  Eigen::Vector3d abc = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double zncc = 0;
};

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

// --- The edge ------------------------------------------------------------------------------

// Per column, the outline's step of the candidate's polarity within edge_search_px of its line,
// to a sub-pixel row.
std::vector<Eigen::Vector2d> EdgePoints(const BeamOptions& o, const BeamFrame& f,
                                        const Candidate& c) {
  std::vector<Eigen::Vector2d> points;
  const double sign = c.mean_step > 0 ? 1.0 : -1.0;
  const int u_begin = std::max(f.roi.x, 1),
            u_end = std::min(f.roi.x + f.roi.width, f.left.cols - 1);
  for (int u = u_begin; u < u_end; ++u) {
    const int centre = static_cast<int>(std::lround(c.line.At(u)));
    const int v0 = centre - o.edge_search_px, v1 = centre + o.edge_search_px;
    if (v0 - 2 < f.rows.start || v1 + 2 >= f.rows.end) continue;
    int best_v = -1;
    double best = 0;
    for (int v = v0; v <= v1; ++v) {
      const double s = sign * StepAt(f, u, v);
      if (s > best) {
        best = s;
        best_v = v;
      }
    }
    if (best_v < 0 || best < o.min_edge_step_grey) continue;
    const double before = sign * StepAt(f, u, best_v - 1), after = sign * StepAt(f, u, best_v + 1);
    const double curvature = before - 2 * best + after;
    const double offset =
        curvature < 0 ? std::clamp(0.5 * (before - after) / curvature, -0.5, 0.5) : 0.0;
    points.emplace_back(u, best_v + offset);
  }
  return points;
}

// A line through the points: least squares, then again without those beyond 4 x `outlier`,
// then beyond `outlier`; the points kept in *kept.
bool FitLine(const std::vector<Eigen::Vector2d>& points, double outlier, Line* line,
             std::vector<Eigen::Vector2d>* kept) {
  std::vector<char> used(points.size(), 1);
  const double u_ref = points.empty() ? 0.0 : points[0].x();
  for (int round = 0; round < 4; ++round) {
    Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
    Eigen::Vector2d atb = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < points.size(); ++i) {
      if (!used[i]) continue;
      const Eigen::Vector2d x(points[i].x() - u_ref, 1.0);
      ata += x * x.transpose();
      atb += x * points[i].y();
    }
    const Eigen::Vector2d centred = ata.ldlt().solve(atb);
    if (!centred.allFinite()) return false;
    *line = Line{centred[0], centred[1] - centred[0] * u_ref};
    for (size_t i = 0; i < points.size(); ++i) {
      used[i] = std::abs(points[i].y() - line->At(points[i].x())) <=
                (round == 0 ? 4.0 * outlier : outlier);
    }
  }
  kept->clear();
  for (size_t i = 0; i < points.size(); ++i) {
    if (used[i]) kept->push_back(points[i]);
  }
  return true;
}

std::string Mm(double metres) {
  std::ostringstream text;
  text.setf(std::ios::fixed);
  text.precision(1);
  text << metres * 1000.0;
  return text.str();
}

}  // namespace

BeamLocator::BeamLocator(const StereoRig& rig, const BeamOptions& options)
    : options_(options), stereo_(rig, options.stereo) {
  options_.Check();
}

BeamResult BeamLocator::Locate(const cv::Mat& left, const cv::Mat& right) const {
  return Locate(left, right, options_.expected_edge_m);
}

// The depth stage's window for the beam: the stretch looked at, from the highest edge to the
// face band below the lowest, at the nearest and the furthest depth.
SearchWindowOptions BeamLocator::Window(const Eigen::Vector3d& expected) const {
  const BeamOptions& o = options_;
  const Camera cam(stereo_.rectification());
  const double hw = o.half_width_mm / 1000.0, sv = o.search_vertical_mm / 1000.0,
               sd = o.search_depth_mm / 1000.0, band = o.face_band_mm / 1000.0;
  double u_min = 1e18, u_max = -1e18, v_min = 1e18, v_max = -1e18;
  for (double z : {expected.z() - sd, expected.z() + sd}) {
    for (double x : {expected.x() - hw, expected.x() + hw}) {
      for (double y : {expected.y() - sv, expected.y() + sv + band}) {
        u_min = std::min(u_min, cam.cx + cam.f * x / z);
        u_max = std::max(u_max, cam.cx + cam.f * x / z);
        v_min = std::min(v_min, cam.cy + cam.fy * y / z);
        v_max = std::max(v_max, cam.cy + cam.fy * y / z);
      }
    }
  }
  auto pixel = [](double c) {
    constexpr double kLimit = 1 << 24;
    return static_cast<int>(std::clamp(c, -kLimit, kLimit));
  };
  SearchWindowOptions window = o.stereo.window;
  window.roi_override_px =
      cv::Rect(cv::Point(pixel(std::floor(u_min)), pixel(std::floor(v_min))),
               cv::Point(pixel(std::ceil(u_max)) + 1, pixel(std::ceil(v_max)) + 1));
  window.min_disparity_override_px = cam.fb / (expected.z() + sd);
  window.max_disparity_override_px = cam.fb / (expected.z() - sd);
  return window;
}

BeamResult BeamLocator::Locate(const cv::Mat& left, const cv::Mat& right,
                               const Eigen::Vector3d& expected) const {
  const BeamOptions& o = options_;
  BeamResult result;
  std::ostringstream message;
  if (!expected.allFinite() || !(expected.z() - o.search_depth_mm / 1000.0 > 0.1)) {
    result.message = "the expected beam edge must be finite and more than " +
                     Mm(o.search_depth_mm / 1000.0 + 0.1) + " mm in front of the camera";
    return result;
  }
  const Camera cam(stereo_.rectification());
  const StereoResult stereo =
      stereo_.Run(left, right, PalletSide::kShort, expected, Window(expected));
  result.timings = stereo.timings;
  result.window = stereo.window;
  result.left_rectified_roi = stereo.left_rectified_roi;
  if (stereo.status != Status::kOk) {
    result.status = Status::kBadInput;
    result.message = stereo.message;
    return result;
  }
  auto start = SteadyClock::now();
  const cv::Rect roi = stereo.disparity.roi_px;
  double lo = 0, hi = 0;
  cv::minMaxLoc(stereo.left_rectified_roi, &lo, &hi);
  cv::Mat photo_left(stereo.left_rectified.size(), CV_32F, cv::Scalar(0));
  cv::Mat photo_right(stereo.right_rectified.size(), CV_32F, cv::Scalar(0));
  {
    const cv::Range rows = stereo.rows_read;
    cv::GaussianBlur(stereo.left_rectified.rowRange(rows), photo_left.rowRange(rows), cv::Size(),
                     o.smoothing_sigma_px, o.smoothing_sigma_px, cv::BORDER_REPLICATE);
    cv::GaussianBlur(stereo.right_rectified.rowRange(rows), photo_right.rowRange(rows), cv::Size(),
                     o.smoothing_sigma_px, o.smoothing_sigma_px, cv::BORDER_REPLICATE);
  }
  const BeamFrame f{cam,
                    roi,
                    stereo.left_rectified,
                    stereo.right_rectified,
                    stereo.rows_read,
                    hi > 255.5 ? 255.0 / hi : 1.0,
                    stereo.disparity.disparity_px,
                    stereo.disparity.valid,
                    photo_left,
                    photo_right};
  result.window_columns = roi.width;

  // The depth stage's plane, where it measured one.
  std::vector<Sample> samples;
  samples.reserve(static_cast<size_t>(cv::countNonZero(f.valid)));
  for (int y = 0; y < roi.height; ++y) {
    const float* d = f.disparity.ptr<float>(y);
    const uint8_t* v = f.valid.ptr<uint8_t>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (v[x])
        samples.push_back({static_cast<float>(roi.x + x), static_cast<float>(roi.y + y), d[x]});
    }
  }
  const double measured = static_cast<double>(samples.size()) / std::max(1, roi.area());
  int seed_pixels = 0;
  const std::optional<Eigen::Vector3d> seed = DepthStagePlane(o, f, samples, &seed_pixels);
  result.timings.Add("beam_seed", MsSince(start));
  start = SteadyClock::now();

  // The outline: the candidate with the face below it and not above it.
  const std::vector<Candidate> candidates = OutlineCandidates(o, f);
  const double band_px = o.face_band_mm / 1000.0 * cam.fy / expected.z();
  const int margin = static_cast<int>(std::ceil(result.window.max_disparity_px)) + 3;
  std::optional<Candidate> outline;
  PhotometricPlane plane;
  Line edge_line;
  std::vector<Eigen::Vector2d> kept;
  const size_t min_columns = static_cast<size_t>(std::ceil(o.min_edge_column_share * roi.width));
  size_t most_edge_columns = 0;  // of the candidates with a face below them but no line
  std::vector<cv::Point> band;
  double best_seen = 0;
  // From the bottom up: a line inside the face has face above it, the face's lower edge none
  // below it; the outline is the lowest with the face below and something else above (a line
  // in the background above the beam may pass too, and is higher).
  size_t chosen = 0;
  for (size_t index = candidates.size(); index-- > 0;) {
    const Candidate& c = candidates[index];
    // The band starts below the beam's top, which shows between the outline and the face's top
    // edge where the camera looks down on it (the top's depth in the image at the expected
    // distance).
    const double v_mid = c.line.At(roi.x + roi.width / 2.0);
    const double top_px = std::max(0.0, (v_mid - cam.cy) * o.beam_depth_mm / 1000.0 / expected.z());
    band = BandPixels(f, c.line, 2.0 + top_px, band_px, margin);
    if (band.size() < 256) continue;
    const std::vector<cv::Point> strip_below =
        BandPixels(f, c.line, 2.0, 2.0 + o.outline_strip_px, margin);
    // With the depth stage's plane, a line whose rows below are not on it is not the outline:
    // skipped before the fit.
    if (seed && PlaneZncc(f, strip_below, *seed, 2) <
                    o.below_share * o.below_share * PlaneZncc(f, band, *seed, 4)) {
      continue;
    }
    const Eigen::Vector3d start_plane = seed ? *seed
                                             : SweepSeed(o, f, band, result.window.min_disparity_px,
                                                         result.window.max_disparity_px);
    const PhotometricPlane fitted = AlignPlane(o, f, band, start_plane);
    best_seen = std::max(best_seen, fitted.zncc);
    const double d_mid =
        PlaneAt(fitted.abc, roi.x + roi.width / 2.0, c.line.At(roi.x + roi.width / 2.0));
    if (fitted.zncc < o.min_band_zncc || !(d_mid >= result.window.min_disparity_px - 1) ||
        !(d_mid <= result.window.max_disparity_px + 1)) {
      continue;
    }
    // A unique match: the agreement falls off with the plane moved.
    const Eigen::Vector3d shift(0.0, 0.0, o.peak_offset_px);
    const double off = std::max(PlaneZncc(f, band, fitted.abc + shift, 2),
                                PlaneZncc(f, band, fitted.abc - shift, 2));
    if (off > o.peak_share * fitted.zncc) continue;
    // The face reaches up to the outline, and what is above it is not on the face.
    const double below = PlaneZncc(f, strip_below, fitted.abc);
    const double above =
        PlaneZncc(f, BandPixels(f, c.line, -2.0 - o.outline_strip_px, -2.0, margin), fitted.abc);
    if (below < o.below_share * fitted.zncc || above > o.above_share * below) continue;
    // The outline's own points must make a line across the window.
    const std::vector<Eigen::Vector2d> points = EdgePoints(o, f, c);
    std::vector<Eigen::Vector2d> on_line;
    Line line;
    if (points.size() < min_columns || !FitLine(points, o.edge_outlier_px, &line, &on_line) ||
        on_line.size() < min_columns) {
      most_edge_columns = std::max(most_edge_columns, on_line.size());
      continue;
    }
    outline = c;
    plane = fitted;
    edge_line = line;
    kept = on_line;
    chosen = index;
    break;
  }
  result.timings.Add("beam_outline", MsSince(start));
  start = SteadyClock::now();
  if (!outline && most_edge_columns > 0) {
    message << "cannot tell where the beam's top edge is: a face is below a step across the "
            << "window, but only " << most_edge_columns << " of " << roi.width
            << " columns show the step on one line";
    result.status = Status::kLowConfidence;
    result.message = message.str();
    return result;
  }
  if (!outline) {
    std::ostringstream text;
    text.precision(3);
    const std::string what = candidates.empty()
                                 ? "no step across the window that could be its outline"
                                 : "no step across the window with a face below it (" +
                                       std::to_string(candidates.size()) + " tried)";
    if (measured >= o.min_measured_share_for_no_rack) {
      result.status = Status::kNoRack;
      text << "no rack beam: " << what << " (the depth stage measured " << measured * 100.0
           << "% of the window)";
    } else {
      result.status = Status::kLowConfidence;
      text << "cannot tell whether a beam is there: " << what << "; the depth stage measured only "
           << measured * 100.0 << "% of the window and the best face below a step matched "
           << best_seen << " (a face without texture cannot be measured)";
    }
    result.message = text.str();
    return result;
  }
  result.band_zncc = plane.zncc;

  result.edge_columns = static_cast<int>(kept.size());
  for (const Eigen::Vector2d& p : kept) result.edge_px.emplace_back(p.x(), p.y());

  // Something nearer than the face just above the edge (a pallet's bottom board, a load) hides
  // the edge: what was found is that thing's lower edge.
  int hidden = 0;
  for (const Eigen::Vector2d& p : kept) {
    const int x = static_cast<int>(p.x()) - roi.x;
    for (int dy = 3; dy <= 8; ++dy) {
      const int y = static_cast<int>(std::floor(p.y())) - dy - roi.y;
      if (y < 0 || y >= roi.height || !f.valid.at<uint8_t>(y, x)) continue;
      if (f.disparity.at<float>(y, x) > PlaneAt(plane.abc, roi.x + x, roi.y + y) + 2.0) ++hidden;
      break;
    }
  }
  if (hidden > static_cast<int>(kept.size()) / 3) {
    result.status = Status::kLowConfidence;
    message << "cannot tell where the beam's top edge is: something nearer than the beam's face "
            << "lies on it in " << hidden << " of " << kept.size()
            << " columns (a pallet or a load on the beam?)";
    result.message = message.str();
    return result;
  }
  // What the depth stage measured of the band on the plane (for the record).
  int on_plane = 0;
  for (const cv::Point& q : band) {
    const int x = q.x - roi.x, y = q.y - roi.y;
    if (x < 0 || y < 0 || x >= roi.width || y >= roi.height || !f.valid.at<uint8_t>(y, x)) continue;
    on_plane +=
        std::abs(f.disparity.at<float>(y, x) - PlaneAt(plane.abc, q.x, q.y)) <= o.plane_inlier_px;
  }
  result.face_share = band.empty() ? 0.0 : static_cast<double>(on_plane) / band.size();

  // The line's covariance over runs of columns.
  const double u_ref = roi.x + roi.width / 2.0;
  Eigen::Matrix2d ltl = Eigen::Matrix2d::Zero();
  std::vector<Eigen::Vector2d> run_g;
  int run_index = std::numeric_limits<int>::min();
  for (const Eigen::Vector2d& p : kept) {
    const Eigen::Vector2d row(p.x() - u_ref, 1.0);
    ltl += row * row.transpose();
    const int run = static_cast<int>(p.x()) / o.edge_run_px;
    if (run != run_index) {
      run_g.emplace_back(Eigen::Vector2d::Zero());
      run_index = run;
    }
    run_g.back() += row * (p.y() - edge_line.At(p.x()));
  }
  Eigen::Matrix2d to_mk;
  to_mk << 1, 0, -u_ref, 1;
  Eigen::Matrix2d line_cov = to_mk * ClusterCovariance<2>(ltl, run_g) * to_mk.transpose();
  // Where the step found lies from the true edge (the blur, the top's two edges a few pixels
  // apart, the kernel): the same for every column, so on k alone.
  line_cov(1, 1) += o.edge_position_sigma_px * o.edge_position_sigma_px;
  Eigen::Matrix<double, 5, 5> theta_cov = Eigen::Matrix<double, 5, 5>::Zero();
  theta_cov.topLeftCorner<3, 3>() = plane.covariance;
  theta_cov.bottomRightCorner<2, 2>() = line_cov;

  Eigen::Matrix<double, 5, 1> theta;
  theta << plane.abc, edge_line.m, edge_line.k;
  const double u0 = roi.x, u1 = roi.x + roi.width - 1.0, origin_x = expected.x();
  // Does the camera look down on the beam's top (the line of sight to the outline goes down)?
  // Then the outline is the top's rear edge, unless a line the top's depth above it shows
  // that this one is the front edge (the top lit unlike the face) and that one the rear.
  const double u_mid = (u0 + u1) / 2;
  const bool looks_down = cam.Ray(u_mid, edge_line.At(u_mid)).y() > 0;
  if (looks_down) {
    const double z = cam.fb / PlaneAt(plane.abc, u_mid, edge_line.At(u_mid));
    const double y = (edge_line.At(u_mid) - cam.cy) * z / cam.fy;
    const double depth = o.beam_depth_mm / 1000.0;
    const double top_px = cam.fy * y * depth / (z * (z + depth));
    for (size_t index = 0; index < chosen && !result.front_edge_seen; ++index) {
      const double gap = edge_line.At(u_mid) - candidates[index].line.At(u_mid);
      if (std::abs(gap - top_px) > o.top_gap_tolerance_px) continue;
      const std::vector<Eigen::Vector2d> points = EdgePoints(o, f, candidates[index]);
      std::vector<Eigen::Vector2d> on_line;
      Line line;
      result.front_edge_seen = points.size() >= min_columns &&
                               FitLine(points, o.edge_outlier_px, &line, &on_line) &&
                               on_line.size() >= min_columns;
    }
  }
  const double top_depth_m = looks_down && !result.front_edge_seen ? o.beam_depth_mm / 1000.0 : 0.0;
  const BeamGeometry geometry = Geometry(cam, theta, u0, u1, origin_x, top_depth_m);
  if (!geometry.ok) {
    result.status = Status::kLowConfidence;
    result.message =
        "cannot tell where the beam is: its face plane and edge do not meet in front of the camera";
    return result;
  }
  Eigen::Matrix<double, 4, 5> jacobian;
  const std::array<double, 5> steps = {1e-7, 1e-7, 1e-4, 1e-7, 1e-4};
  for (int i = 0; i < 5; ++i) {
    Eigen::Matrix<double, 5, 1> plus = theta, minus = theta;
    plus[i] += steps[i];
    minus[i] -= steps[i];
    const BeamGeometry gp = Geometry(cam, plus, u0, u1, origin_x, top_depth_m);
    const BeamGeometry gm = Geometry(cam, minus, u0, u1, origin_x, top_depth_m);
    jacobian.col(i) = (gp.figures - gm.figures) / (2 * steps[i]);
  }
  Eigen::Matrix4d cov = jacobian * theta_cov * jacobian.transpose();
  // The beam's depth assumed: the front edge's height moves with it where the outline is the
  // top's rear edge.
  if (looks_down && !result.front_edge_seen) {
    const double step = 1e-3;
    const BeamGeometry deeper = Geometry(cam, theta, u0, u1, origin_x, top_depth_m + step);
    const Eigen::Vector4d along_depth = (deeper.figures - geometry.figures) / step;
    const double sigma = o.beam_depth_sigma_mm / 1000.0;
    cov += along_depth * along_depth.transpose() * sigma * sigma;
  }
  result.camera_from_beam = geometry.camera_from_beam;
  result.edge_m = geometry.camera_from_beam.translation();
  result.angles = YawPitchRollFromRotation(geometry.camera_from_beam.linear());
  result.height_sigma_mm = std::sqrt(std::max(0.0, cov(0, 0))) * 1000.0;
  result.depth_sigma_mm = std::sqrt(std::max(0.0, cov(1, 1))) * 1000.0;
  result.yaw_sigma_deg = std::sqrt(std::max(0.0, cov(2, 2))) * kDegPerRad;
  result.roll_sigma_deg = std::sqrt(std::max(0.0, cov(3, 3))) * kDegPerRad;
  result.timings.Add("beam_pose", MsSince(start));

  message.setf(std::ios::fixed);
  message.precision(1);
  message << "the beam's top front edge at (" << result.edge_m.x() * 1000 << ", "
          << result.edge_m.y() * 1000 << ", " << result.edge_m.z() * 1000 << ") mm, yaw ";
  message.precision(2);
  message << result.angles.yaw_deg << " deg";
  if (!cov.allFinite() || result.height_sigma_mm > o.max_height_sigma_mm ||
      result.depth_sigma_mm > o.max_depth_sigma_mm || result.yaw_sigma_deg > o.max_yaw_sigma_deg) {
    result.status = Status::kLowConfidence;
    std::ostringstream why;
    why.setf(std::ios::fixed);
    why.precision(2);
    why << "too uncertain to act on: " << message.str() << " with 1-sigma height "
        << result.height_sigma_mm << " mm, depth " << result.depth_sigma_mm << " mm, yaw "
        << result.yaw_sigma_deg << " deg (at most " << o.max_height_sigma_mm << ", "
        << o.max_depth_sigma_mm << ", " << o.max_yaw_sigma_deg << ")";
    result.message = why.str();
    return result;
  }
  result.status = Status::kFound;
  result.message = message.str();
  return result;
}

}  // namespace pallet
