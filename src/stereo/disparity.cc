#include "pallet/stereo/disparity.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/require.h"
#include "../core/side_by_side.h"
#include "../core/vector_clones.h"
#include "image_noise.h"
#include "segment_completion.h"
#include "speckle_filter.h"

namespace pallet {
namespace {

constexpr char kDisparity[] = "disparity: ";  // what Check()'s errors begin with

// Row `y` of a CV_32F image at x, by Lanczos interpolation (a = 3, six taps, normalised, from a
// table of 1/1024 px phases): its error depends far less on the sub-pixel phase than a cubic's,
// so the refined disparities are not drawn toward integers. The caller keeps 2 <= x < cols - 3.
struct LanczosTable {
  static constexpr int kPhases = 1024;
  LanczosTable() {
    for (int phase = 0; phase <= kPhases; ++phase) {
      const double t = static_cast<double>(phase) / kPhases;
      double sum = 0;
      for (int i = 0; i < 6; ++i) {
        const double u = (t - (i - 2)) * M_PI;
        const double w = std::abs(u) < 1e-9 ? 1.0 : 3.0 * std::sin(u) * std::sin(u / 3.0) / (u * u);
        weights[phase][i] = static_cast<float>(w);
        sum += w;
      }
      for (int i = 0; i < 6; ++i) weights[phase][i] = static_cast<float>(weights[phase][i] / sum);
    }
  }
  float weights[kPhases + 1][6];
};

inline float SampleRowLanczos3(const cv::Mat& image, float x, int y) {
  static const LanczosTable table;
  const int x0 = static_cast<int>(std::floor(x));
  const float* w = table.weights[static_cast<int>((x - x0) * LanczosTable::kPhases + 0.5f)];
  const float* p = image.ptr<float>(y) + x0 - 2;
  return w[0] * p[0] + w[1] * p[1] + w[2] * p[2] + w[3] * p[3] + w[4] * p[4] + w[5] * p[5];
}

// The images and the region the refinement works on: `work` is the search window grown by the
// windows' radius, in the coordinates of `right` (the band of rows ComputeDisparity reads, full
// width); `left` is the work area of the left image.
struct WorkArea {
  cv::Rect work;
  cv::Mat left;   // CV_32F, the work area of the left image (8-bit scale)
  cv::Mat right;  // CV_32F, the rows of the right image that are read (8-bit scale)
};

// Whether pixel (x, y) of the work area, at disparity d, matches on its cross-shaped support.
// The arms are found on the left image first (a cross too small to judge costs nothing more),
// then their samples are compared with the right image shifted by d: a ZNCC of at least min_zncc,
// or (with `noise`: the growing step) a cross of at least grow_noise_min_samples samples whose two
// sides agree within their noise as Validate judges a window, so that a faint texture is not
// taken for a void. A flat void (no variance beyond its noise) matches neither way.
bool CrossMatches(const DisparityOptions& o, const WorkArea& a, const NoiseModel* noise, int x,
                  int y, float d) {
  const cv::Mat& l = a.left;
  const float* l_row = l.ptr<float>(y);
  const float centre = l_row[x];
  const float threshold = std::max(static_cast<float>(o.arm_min_threshold),
                                   static_cast<float>(o.arm_relative_threshold) * centre);
  const int max_arm = o.arm_max_length_px;
  auto similar = [&](float v) { return std::abs(v - centre) <= threshold; };
  int arm_left = 0, arm_right = 0, arm_up = 0, arm_down = 0;
  while (arm_left < max_arm && x - arm_left > 0 && similar(l_row[x - arm_left - 1])) ++arm_left;
  while (arm_right < max_arm && x + arm_right + 1 < l.cols && similar(l_row[x + arm_right + 1])) {
    ++arm_right;
  }
  while (arm_up < max_arm && y - arm_up > 0 && similar(l.ptr<float>(y - arm_up - 1)[x])) ++arm_up;
  while (arm_down < max_arm && y + arm_down + 1 < l.rows &&
         similar(l.ptr<float>(y + arm_down + 1)[x])) {
    ++arm_down;
  }
  if (1 + arm_left + arm_right + arm_up + arm_down < o.arm_min_samples) return false;
  // Every sample is on an image row and shifted by the same d: one interpolation weight,
  // R(xr - weight) = (1 - w) R(xr) + w R(xr - 1) with xr = work.x + qx - shift, inside [1, cols).
  const int shift = static_cast<int>(std::floor(d));
  const float weight = d - static_cast<float>(shift);
  const int offset = a.work.x - shift;
  float sum_l = 0, sum_r = 0, sum_ll = 0, sum_rr = 0, sum_lr = 0;
  int count = 0;
  auto add = [&](float lv, const float* r_row, int xr) {
    const float rv = (1.0f - weight) * r_row[xr] + weight * r_row[xr - 1];
    sum_l += lv;
    sum_r += rv;
    sum_ll += lv * lv;
    sum_rr += rv * rv;
    sum_lr += lv * rv;
    ++count;
  };
  // The horizontal arm (with the centre), its columns clipped to the right image.
  const int x_begin = std::max(x - arm_left, 1 - offset);
  const int x_end = std::min(x + arm_right, a.right.cols - 1 - offset);
  const float* r_row = a.right.ptr<float>(a.work.y + y);
  for (int qx = x_begin; qx <= x_end; ++qx) add(l_row[qx], r_row, qx + offset);
  // The vertical arm (without the centre): one column.
  const int xr = x + offset;
  if (xr >= 1 && xr < a.right.cols) {
    for (int qy = y - arm_up; qy <= y + arm_down; ++qy) {
      if (qy != y) add(l.ptr<float>(qy)[x], a.right.ptr<float>(a.work.y + qy), xr);
    }
  }
  if (count < o.arm_min_samples) return false;
  const float n = static_cast<float>(count);
  const float var_l = sum_ll / n - (sum_l / n) * (sum_l / n);
  const float var_r = sum_rr / n - (sum_r / n) * (sum_r / n);
  const float min_var = static_cast<float>(o.min_window_stddev * o.min_window_stddev);
  if (var_l < min_var || var_r < min_var) return false;  // nothing to verify the match with
  const float cov = sum_lr / n - (sum_l / n) * (sum_r / n);
  if (cov / std::sqrt(var_l * var_r) >= static_cast<float>(o.min_zncc)) return true;
  if (noise == nullptr || count < o.grow_noise_min_samples) return false;
  const float s2 = noise->At(sum_l / n);
  const float min_signal = static_cast<float>(o.min_noise_signal_ratio) * s2;
  // The residual of a correct match holds both images' noise: twice the variance.
  const float max_residual = static_cast<float>(2.0 * o.max_noise_residual_ratio) * s2;
  return cov > 0.0f && var_l >= min_signal && var_r >= min_signal &&
         var_l - cov * cov / var_r <= max_residual;
}

// Removes valid pixels near the border of the valid region whose cross does not match at their
// disparity: window fattening of the block matcher into voids.
void RemoveFattening(const DisparityOptions& o, const WorkArea& a, const cv::Mat& disparity,
                     cv::Mat* valid) {
  const int radius = o.block_size_px / 2 + 1;
  // Fattening comes from depth edges, where a block straddles a void; the holes of a few pixels
  // that the matcher's checks leave inside a surface are closed first, so their rims are not
  // checked too.
  // (The two halves of the rows side by side, each with the rows the closing and the erosion
  // reach beyond it.)
  cv::Mat interior(valid->size(), CV_8U);
  auto part = [&](int y0, int y1) {
    const int reach = 2 + 2 + radius;
    const int a = std::max(0, y0 - reach), b = std::min(valid->rows, y1 + reach);
    cv::Mat closed, eroded;
    cv::morphologyEx(valid->rowRange(a, b), closed, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_RECT, {5, 5}), {-1, -1}, 1,
                     cv::BORDER_REPLICATE);
    cv::erode(closed, eroded,
              cv::getStructuringElement(cv::MORPH_RECT, {2 * radius + 1, 2 * radius + 1}), {-1, -1},
              1, cv::BORDER_REPLICATE);
    eroded.rowRange(y0 - a, y1 - a).copyTo(interior.rowRange(y0, y1));
  };
  const int middle = valid->rows / 2;
  SideBySide([&] { part(0, middle); }, [&] { part(middle, valid->rows); });
  cv::parallel_for_(cv::Range(0, valid->rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      uint8_t* v = valid->ptr<uint8_t>(y);
      const uint8_t* in = interior.ptr<uint8_t>(y);
      const float* d = disparity.ptr<float>(y);
      for (int x = 0; x < valid->cols; ++x) {
        if (v[x] && !in[x] && !CrossMatches(o, a, nullptr, x, y, d[x])) v[x] = 0;
      }
    }
  });
}

// Grows the valid region ring by ring into invalid pixels whose cross matches at the disparity
// `hypothesis(x, y, neighbour_mean)` proposes (NaN: none): face pixels that block matching lost at
// depth edges.
template <typename Hypothesis>
void GrowValid(const DisparityOptions& o, const WorkArea& a, const NoiseModel* noise,
               const Hypothesis& hypothesis, cv::Mat* disparity, cv::Mat* valid) {
  const int rows = valid->rows, cols = valid->cols;
  std::vector<cv::Point> frontier;
  // The first ring: invalid pixels with a valid 4-neighbour, row by row.
  std::vector<uint8_t> touches(cols);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* v = valid->ptr<uint8_t>(y);
    const uint8_t* up = valid->ptr<uint8_t>(std::max(y - 1, 0));
    const uint8_t* down = valid->ptr<uint8_t>(std::min(y + 1, rows - 1));
    // The row itself stands in for a missing row above or below (it is invalid where this
    // matters); the end columns have one horizontal neighbour.
    touches[0] = static_cast<uint8_t>(~v[0] & ((cols > 1 ? v[1] : 0) | up[0] | down[0]));
    for (int x = 1; x + 1 < cols; ++x) {
      touches[x] = static_cast<uint8_t>(~v[x] & (v[x - 1] | v[x + 1] | up[x] | down[x]));
    }
    if (cols > 1) {
      touches[cols - 1] =
          static_cast<uint8_t>(~v[cols - 1] & (v[cols - 2] | up[cols - 1] | down[cols - 1]));
    }
    for (int x = 0; x < cols; ++x) {
      // Eight columns at a time where none touches (most of a row).
      if (x + 8 <= cols) {
        uint64_t eight;
        std::memcpy(&eight, &touches[x], sizeof(eight));
        if (eight == 0) {
          x += 7;
          continue;
        }
      }
      if (touches[x]) frontier.emplace_back(x, y);
    }
  }
  // The ring (1, 2, ...) in which a pixel was last queued: each is queued once per ring.
  cv::Mat queued(rows, cols, CV_8U, cv::Scalar(0));
  std::vector<float> verdict;
  std::vector<cv::Point> accepted, next;
  for (int ring = 0; ring < o.grow_iterations && !frontier.empty(); ++ring) {
    // Each candidate's verdict depends only on the region before this ring: decide them side
    // by side, then apply.
    verdict.assign(frontier.size(), std::numeric_limits<float>::quiet_NaN());
    cv::parallel_for_(cv::Range(0, static_cast<int>(frontier.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        const cv::Point& p = frontier[i];
        float sum = 0;
        int n = 0;
        const int q[4][2] = {{p.x - 1, p.y}, {p.x + 1, p.y}, {p.x, p.y - 1}, {p.x, p.y + 1}};
        for (const auto& c : q) {
          if (c[0] < 0 || c[1] < 0 || c[0] >= cols || c[1] >= rows) continue;
          if (!valid->at<uint8_t>(c[1], c[0])) continue;
          sum += disparity->at<float>(c[1], c[0]);
          ++n;
        }
        if (n == 0) continue;
        const float d = hypothesis(p.x, p.y, sum / n);
        if (std::isfinite(d) && CrossMatches(o, a, noise, p.x, p.y, d)) verdict[i] = d;
      }
    });
    accepted.clear();
    for (size_t i = 0; i < frontier.size(); ++i) {
      if (!std::isfinite(verdict[i])) continue;
      const cv::Point& p = frontier[i];
      valid->at<uint8_t>(p) = 255;
      disparity->at<float>(p) = verdict[i];
      accepted.push_back(p);
    }
    // The next ring: the invalid 4-neighbours of the accepted pixels (which touch those).
    const uint8_t stamp = static_cast<uint8_t>(ring + 1);  // grow_iterations <= 255
    next.clear();
    for (const cv::Point& p : accepted) {
      const int q[4][2] = {{p.x - 1, p.y}, {p.x + 1, p.y}, {p.x, p.y - 1}, {p.x, p.y + 1}};
      for (const auto& c : q) {
        if (c[0] < 0 || c[1] < 0 || c[0] >= cols || c[1] >= rows) continue;
        uint8_t& mark = queued.at<uint8_t>(c[1], c[0]);
        if (valid->at<uint8_t>(c[1], c[0]) || mark == stamp) continue;
        mark = stamp;
        next.emplace_back(c[0], c[1]);
      }
    }
    std::swap(frontier, next);
  }
}

// A disparity plane of a tile: d(x, y) = a + b (x - x0) + c (y - y0), work-area pixels.
struct TilePlane {
  double a = 0, b = 0, c = 0;
  double x0 = 0, y0 = 0;
  bool ok = false;
  int pixels = 0;  // how many pixels the photometric fit used
  double At(double x, double y) const { return a + b * (x - x0) + c * (y - y0); }
};

struct TilePixel {
  int x, y;
  float d0;
};

// Some of a tile's pixels: room for the whole tile, the first `count` taken. Filled branch-free
// (whether a pixel is taken is what no predictor guesses): each one offered is written, and the
// count moves on for those taken.
struct TilePixels {
  std::vector<TilePixel> storage;
  int count = 0;
  void Reset(int capacity) {
    if (static_cast<int>(storage.size()) < capacity) storage.resize(capacity);
    count = 0;
  }
  void Offer(const TilePixel& p, bool take) {
    storage[count] = p;
    count += take;
  }
  int size() const { return count; }
  const TilePixel* begin() const { return storage.data(); }
  const TilePixel* end() const { return storage.data() + count; }
};

// Least squares plane through the pixels' block-matching disparities, refitted on the pixels
// within `inlier` of the first fit.
TilePlane FitPlane(const TilePixels& pixels, double x0, double y0, double inlier) {
  TilePlane plane;
  plane.x0 = x0;
  plane.y0 = y0;
  for (int round = 0; round < 2; ++round) {
    // The normal equations' sums, about (x0, y0).
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, sd = 0, sxd = 0, syd = 0;
    for (const TilePixel& p : pixels) {
      const double dx = p.x - x0, dy = p.y - y0, d = p.d0;
      // The refit's outliers add zeros (branch-free: the same sums as leaving them out).
      const double m =
          round == 0 || std::abs(d - (plane.a + plane.b * dx + plane.c * dy)) < inlier ? 1.0 : 0.0;
      const double mx = m * dx, my = m * dy;
      n += m;
      sx += mx;
      sy += my;
      sxx += mx * dx;
      sxy += mx * dy;
      syy += my * dy;
      sd += m * d;
      sxd += mx * d;
      syd += my * d;
    }
    if (n < 3) return plane;  // the first round's plane, if any
    Eigen::Matrix3d a;
    // A tiny ridge keeps thin strips (one row or column) solvable: their slope stays 0.
    a << n, sx, sy, sx, sxx + 1e-3, sxy, sy, sxy, syy + 1e-3;
    const Eigen::Vector3d p = a.ldlt().solve(Eigen::Vector3d(sd, sxd, syd));
    plane.a = p(0);
    plane.b = p(1);
    plane.c = p(2);
    plane.ok = true;
  }
  return plane;
}

// Photometric Gauss-Newton on a plane's pixels: drives the Huber-weighted residuals
// L(x, y) - (g R(x - d(x, y), y) + o) to zero over (a, b, c, g, o). The Jacobian takes the
// left image's central-difference gradient at the pixel (inverse compositional), not the
// gradient of the interpolated right image: the latter correlates with the right image's noise
// by an amount that depends on the sub-pixel phase, which biases the estimate toward integer
// disparities.
void RefinePlane(const DisparityOptions& o, const WorkArea& area, const TilePixels& pixels,
                 TilePlane* plane) {
  constexpr double kHuberGrey = 6.0;
  double gain = 1.0, offset = 0.0;
  const float right_limit = static_cast<float>(area.right.cols - 4);
  for (int iteration = 0; iteration < o.refine_iterations; ++iteration) {
    // The normal equations' sums, in scalars (the compiler keeps them in registers): the lower
    // triangle of H = sum w j j^T and g = sum w r j, with j = (gain G, gain G dx, gain G dy,
    // -R, -1).
    double h00 = 0, h10 = 0, h11 = 0, h20 = 0, h21 = 0, h22 = 0, h30 = 0, h31 = 0, h32 = 0, h33 = 0,
           h40 = 0, h41 = 0, h42 = 0, h43 = 0, h44 = 0;
    double g0 = 0, g1 = 0, g2 = 0, g3 = 0, g4 = 0;
    int n = 0;
    for (const TilePixel& p : pixels) {
      const double d = plane->At(p.x, p.y);
      const float xr = static_cast<float>(area.work.x + p.x - d);
      if (xr < 2.0f || xr > right_limit) continue;
      const double r_value = SampleRowLanczos3(area.right, xr, area.work.y + p.y);
      const float* row = area.left.ptr<float>(p.y);
      const int xl = std::clamp(p.x, 1, area.left.cols - 2);
      const double g_value = 0.5 * (row[xl + 1] - row[xl - 1]);
      const double residual = row[p.x] - (gain * r_value + offset);
      const double dx = p.x - plane->x0, dy = p.y - plane->y0;
      const double j0 = gain * g_value, j1 = j0 * dx, j2 = j0 * dy, j3 = -r_value;
      const double w = std::abs(residual) < kHuberGrey ? 1.0 : kHuberGrey / std::abs(residual);
      const double wj0 = w * j0, wj1 = w * j1, wj2 = w * j2, wj3 = w * j3;
      h00 += wj0 * j0;
      h10 += wj1 * j0;
      h11 += wj1 * j1;
      h20 += wj2 * j0;
      h21 += wj2 * j1;
      h22 += wj2 * j2;
      h30 += wj3 * j0;
      h31 += wj3 * j1;
      h32 += wj3 * j2;
      h33 += wj3 * j3;
      h40 -= wj0;
      h41 -= wj1;
      h42 -= wj2;
      h43 -= wj3;
      h44 += w;
      g0 += wj0 * residual;
      g1 += wj1 * residual;
      g2 += wj2 * residual;
      g3 += wj3 * residual;
      g4 -= w * residual;
      ++n;
    }
    Eigen::Matrix<double, 5, 5> h;
    h << h00, 0, 0, 0, 0, h10, h11, 0, 0, 0, h20, h21, h22, 0, 0, h30, h31, h32, h33, 0, h40, h41,
        h42, h43, h44;
    Eigen::Matrix<double, 5, 1> g;
    g << g0, g1, g2, g3, g4;
    if (n < o.min_plane_pixels) return;
    plane->pixels = n;
    Eigen::Matrix<double, 5, 5> full = h.selfadjointView<Eigen::Lower>();
    full(1, 1) += 1e-3;
    full(2, 2) += 1e-3;
    const Eigen::Matrix<double, 5, 1> step = full.ldlt().solve(-g);
    if (!step.allFinite()) return;
    plane->a += std::clamp(step(0), -1.0, 1.0);
    plane->b += std::clamp(step(1), -0.1, 0.1);
    plane->c += std::clamp(step(2), -0.1, 0.1);
    gain = std::clamp(gain + step(3), 0.5, 2.0);
    offset += step(4);
  }
}

// Refines every valid pixel's disparity to its tile's plane (or the nearer of two planes).
// Keeps, per tile, the planes for the growing step.
struct TileGrid {
  int size = 16;
  int tiles_x = 0;
  std::vector<std::array<TilePlane, 2>> planes;
  const std::array<TilePlane, 2>& At(int x, int y) const {
    return planes[(y / size) * tiles_x + x / size];
  }
};

// One plane of BlendTilePlanes along a row segment: value(x) = offset + slope x and the tent
// weight weight0 + weight_slope x (times the plane's pixel count).
struct BlendPlane {
  float offset, slope, weight0, weight_slope;
};

// BlendTilePlanes for the pixels [x_begin, x_end) of a row (at most 128), whose surrounding
// tiles' planes are `planes`: plane by plane over the pixels, branch-free, so the loops
// vectorise.
PALLET_VECTOR_CLONES
void BlendSegment(const BlendPlane* planes, int count, int x_begin, int x_end, float agree,
                  const uint8_t* __restrict__ v, float* __restrict__ d) {
  float sum[128], weight[128];
  const int n = x_end - x_begin;
  const float* own = d + x_begin;  // based on d
  for (int i = 0; i < n; ++i) sum[i] = weight[i] = 0.0f;
  for (int k = 0; k < count; ++k) {
    const BlendPlane p = planes[k];
    for (int i = 0; i < n; ++i) {
      const float fx = static_cast<float>(x_begin + i);
      const float value = p.offset + p.slope * fx;
      const float agrees = static_cast<float>(std::abs(value - own[i]) < agree);
      const float w = agrees * (p.weight0 + p.weight_slope * fx);
      sum[i] += w * value;
      weight[i] += w;
    }
  }
  for (int i = 0; i < n; ++i) {
    const float blended = sum[i] / std::max(weight[i], 1e-30f);
    const bool use = (v[x_begin + i] != 0) & (weight[i] > 1e-6f);
    d[x_begin + i] = use ? blended : own[i];
  }
}

// Blends each pixel's disparity over the planes of the four tiles whose centres surround it, with
// bilinear weights times the planes' pixel counts, among the planes that agree with its own
// within kAgreePx: the field becomes continuous across tile borders, the planes' noise averages
// down, a plane fitted on a thin sliver of a tile defers to its full neighbours, and planes
// across a depth edge (which disagree) stay apart.
void BlendTilePlanes(const TileGrid& grid, const cv::Mat& valid, cv::Mat* disparity) {
  constexpr float kAgreePx = 0.3f;
  const int tiles_y = static_cast<int>(grid.planes.size()) / grid.tiles_x;
  const double size = grid.size;
  cv::parallel_for_(cv::Range(0, disparity->rows), [&](const cv::Range& rows) {
    BlendPlane planes[8];
    for (int y = rows.start; y < rows.end; ++y) {
      float* d = disparity->ptr<float>(y);
      const uint8_t* v = valid.ptr<uint8_t>(y);
      // The tile rows whose centres bracket y, and the columns' segments between two tile
      // columns' centres (x where floor((x + 0.5) / size - 0.5) is the same).
      const double ty = (y + 0.5) / size - 0.5;
      const int ty0 = static_cast<int>(std::floor(ty));
      for (int tx0 = -1; tx0 < grid.tiles_x; ++tx0) {
        const int x_begin = std::max(0, tx0 * grid.size + grid.size / 2);
        const int x_end = std::min(disparity->cols, (tx0 + 1) * grid.size + grid.size / 2);
        if (x_begin >= x_end) continue;
        int count = 0;
        for (int j = ty0; j <= ty0 + 1; ++j) {
          if (j < 0 || j >= tiles_y) continue;
          const double wy = 1.0 - std::abs(ty - j);
          for (int i = tx0; i <= tx0 + 1; ++i) {
            if (i < 0 || i >= grid.tiles_x) continue;
            // The tent along x, 1 - |tx - i| with tx = (x + 0.5) / size - 0.5, is
            // 1 + sign (tx - i) on the segment (tx in [tx0, tx0 + 1)): linear in x.
            const double sign = i == tx0 ? -1.0 : 1.0;
            const double tent0 = 1.0 + sign * ((0.5 / size - 0.5) - i);
            const double tent_slope = sign / size;
            for (const TilePlane& plane : grid.planes[j * grid.tiles_x + i]) {
              if (!plane.ok) continue;
              const double scale = wy * plane.pixels;
              planes[count++] = {
                  static_cast<float>(plane.a - plane.b * plane.x0 + plane.c * (y - plane.y0)),
                  static_cast<float>(plane.b), static_cast<float>(scale * tent0),
                  static_cast<float>(scale * tent_slope)};
            }
          }
        }
        BlendSegment(planes, count, x_begin, x_end, kAgreePx, v, d);
      }
    }
  });
}

TileGrid RefineByTilePlanes(const DisparityOptions& o, const WorkArea& area, cv::Mat* disparity,
                            cv::Mat* valid_mask) {
  const cv::Mat& valid = *valid_mask;
  TileGrid grid;
  grid.size = o.tile_size_px;
  grid.tiles_x = (disparity->cols + grid.size - 1) / grid.size;
  const int tiles_y = (disparity->rows + grid.size - 1) / grid.size;
  grid.planes.resize(static_cast<size_t>(grid.tiles_x) * tiles_y);
  cv::parallel_for_(cv::Range(0, grid.tiles_x * tiles_y), [&](const cv::Range& range) {
    TilePixels pixels, first, second;
    for (int t = range.start; t < range.end; ++t) {
      const int tx = t % grid.tiles_x, ty = t / grid.tiles_x;
      const cv::Rect tile = cv::Rect(tx * grid.size, ty * grid.size, grid.size, grid.size) &
                            cv::Rect(0, 0, disparity->cols, disparity->rows);
      const int capacity = tile.area();
      pixels.Reset(capacity);
      for (int y = tile.y; y < tile.br().y; ++y) {
        const uint8_t* v = valid.ptr<uint8_t>(y);
        const float* d = disparity->ptr<float>(y);
        for (int x = tile.x; x < tile.br().x; ++x) pixels.Offer({x, y, d[x]}, v[x] != 0);
      }
      if (pixels.size() < o.min_plane_pixels) continue;
      const double cx = tile.x + tile.width / 2.0, cy = tile.y + tile.height / 2.0;
      std::array<TilePlane, 2>& planes = grid.planes[t];
      planes[0] = FitPlane(pixels, cx, cy, o.plane_inlier_px);
      second.Reset(capacity);
      for (const TilePixel& p : pixels) {
        second.Offer(p, std::abs(p.d0 - planes[0].At(p.x, p.y)) >= o.plane_inlier_px);
      }
      if (second.size() >= o.min_plane_pixels) {
        planes[1] = FitPlane(second, cx, cy, o.plane_inlier_px);
      }
      // Each pixel to the plane nearer its block-matching disparity.
      first.Reset(capacity);
      second.Reset(capacity);
      for (const TilePixel& p : pixels) {
        const double e0 = std::abs(p.d0 - planes[0].At(p.x, p.y));
        const double e1 = planes[1].ok ? std::abs(p.d0 - planes[1].At(p.x, p.y)) : 1e9;
        // Off both local surfaces: a mismatch of the block matcher.
        const bool off = std::min(e0, e1) >= o.plane_inlier_px;
        if (off) valid_mask->at<uint8_t>(p.y, p.x) = 0;
        first.Offer(p, !off && e0 <= e1);
        second.Offer(p, !off && e0 > e1);
      }
      if (first.size() >= o.min_plane_pixels) {
        RefinePlane(o, area, first, &planes[0]);
      } else {
        planes[0].ok = false;
      }
      if (planes[1].ok && second.size() >= o.min_plane_pixels) {
        RefinePlane(o, area, second, &planes[1]);
      } else {
        planes[1].ok = false;
      }
      for (const TilePixels* members : {&first, &second}) {
        const TilePlane& plane = planes[members == &first ? 0 : 1];
        if (!plane.ok) continue;
        for (const TilePixel& p : *members) {
          disparity->at<float>(p.y, p.x) = static_cast<float>(plane.At(p.x, p.y));
        }
      }
    }
  });
  BlendTilePlanes(grid, valid, disparity);
  return grid;
}

// Row y of the right image sampled at (x - d(x, y), y) for every pixel x of the work area's row,
// by linear interpolation along the row (rectified rows are epipolar lines); no shift where d is
// NaN, the row's end pixel beyond its ends.
PALLET_VECTOR_CLONES
void WarpRightRow(const WorkArea& a, const float* __restrict__ d, int y,
                  float* __restrict__ warped) {
  const int last = a.right.cols - 1, n = a.left.cols;
  const float* __restrict__ r = a.right.ptr<float>(a.work.y + y);
  const float x_offset = static_cast<float>(a.work.x), x_max = static_cast<float>(last);
  for (int x = 0; x < n; ++x) {
    const float shift = d[x] == d[x] ? d[x] : 0.0f;  // NaN: no shift
    const float xr = std::min(std::max(x_offset + static_cast<float>(x) - shift, 0.0f), x_max);
    const int i0 = static_cast<int>(xr);  // xr >= 0: truncation is floor
    const int i1 = std::min(i0 + 1, last);
    const float t = xr - static_cast<float>(i0);
    warped[x] = (1.0f - t) * r[i0] + t * r[i1];
  }
}

// One band of rows of MatchGradientSad: for every disparity index k, the sums over the block's
// rows of the absolute differences (span columns), and those differences for each of the
// block's rows (a ring of `block` rows), so a row that leaves the block is subtracted without
// being computed again.
struct SadBand {
  int num_d = 0, span = 0, width = 0, block = 0;
  std::vector<uint16_t> vertical;          // num_d x span
  std::vector<uint8_t> ring;               // block x num_d x span
  std::vector<uint16_t> costs;             // num_d x width: the block sums of the current row
  std::vector<uint16_t> doubled, scratch;  // span
  std::vector<uint16_t> best, second, best_k;
  // The right view's winners, indexed by x - k + num_d (the right pixel of left x at index k).
  std::vector<uint16_t> right_best, right_k;
  // The left image's |gradient| summed over the block's rows (span) and over the block (width).
  std::vector<uint16_t> texture_vertical, texture;
  // Per left pixel (width): the costs at its winner's index - 1 and + 1, its right pixel's winner.
  std::vector<uint16_t> before, after, right_of_winner;

  SadBand(int num_d_, int span_, int width_, int block_)
      : num_d(num_d_),
        span(span_),
        width(width_),
        block(block_),
        vertical(static_cast<size_t>(num_d) * span),
        ring(static_cast<size_t>(block) * num_d * span),
        costs(static_cast<size_t>(num_d) * width),
        doubled(span),
        scratch(span),
        best(width),
        second(width),
        best_k(width),
        right_best(width + num_d),
        right_k(width + num_d),
        texture_vertical(span),
        texture(width),
        before(width),
        after(width),
        right_of_winner(width) {}
};

// The texture's vertical sums: adds |g - flat| of row `in` and subtracts that of row `out` (either
// may be null).
PALLET_VECTOR_CLONES
void SlideTextureRows(const uint8_t* __restrict__ in, const uint8_t* __restrict__ out, int n,
                      uint8_t flat, uint16_t* __restrict__ sums) {
  if (in) {
    for (int c = 0; c < n; ++c) {
      sums[c] = static_cast<uint16_t>(sums[c] + (in[c] > flat ? in[c] - flat : flat - in[c]));
    }
  }
  if (out) {
    for (int c = 0; c < n; ++c) {
      sums[c] = static_cast<uint16_t>(sums[c] - (out[c] > flat ? out[c] - flat : flat - out[c]));
    }
  }
}

// sums[x] = vertical[x] + ... + vertical[x + block - 1] for x in [0, n).
PALLET_VECTOR_CLONES
void BoxRow(const uint16_t* __restrict__ vertical, int n, int block, uint16_t* __restrict__ sums) {
  for (int x = 0; x < n; ++x) sums[x] = vertical[x];
  for (int i = 1; i < block; ++i) {
    const uint16_t* __restrict__ shifted = vertical + i;
    for (int x = 0; x < n; ++x) sums[x] = static_cast<uint16_t>(sums[x] + shifted[x]);
  }
}

// Puts the absolute differences between left row `l` and right row `r` (at index k: r shifted by
// num_d - k) into ring slot `slot` and adds them to the vertical sums; with `replace`, the slot's
// old differences are subtracted first.
PALLET_VECTOR_CLONES
void SadPutRow(SadBand* band, const uint8_t* __restrict__ l, const uint8_t* r, int slot,
               bool replace) {
  const int span = band->span;
  for (int k = 0; k < band->num_d; ++k) {
    const uint8_t* __restrict__ rr = r + band->num_d - k;
    uint8_t* __restrict__ ad =
        &band->ring[(static_cast<size_t>(slot) * band->num_d + k) * static_cast<size_t>(span)];
    uint16_t* __restrict__ v = &band->vertical[static_cast<size_t>(k) * span];
    if (replace) {
      for (int c = 0; c < span; ++c) {
        const uint8_t a = l[c] > rr[c] ? l[c] - rr[c] : rr[c] - l[c];
        v[c] = static_cast<uint16_t>(v[c] - ad[c] + a);
        ad[c] = a;
      }
    } else {
      for (int c = 0; c < span; ++c) {
        const uint8_t a = l[c] > rr[c] ? l[c] - rr[c] : rr[c] - l[c];
        v[c] = static_cast<uint16_t>(v[c] + a);
        ad[c] = a;
      }
    }
  }
}

// The block sums of the current row at every disparity (the vertical sums boxed over `block`
// columns by doubling: sums of 1, 2, 4, 8 ... columns, added for the bits of `block`), the
// winner of each left pixel and of each right pixel, and each left pixel's best cost away from
// its winner's neighbours.
PALLET_VECTOR_CLONES
void SadRowWinners(SadBand* band) {
  const int width = band->width, span = band->span, num_d = band->num_d;
  std::fill(band->best.begin(), band->best.end(), UINT16_MAX);
  std::fill(band->second.begin(), band->second.end(), UINT16_MAX);
  std::fill(band->best_k.begin(), band->best_k.end(), 0);
  std::fill(band->right_best.begin(), band->right_best.end(), UINT16_MAX);
  std::fill(band->right_k.begin(), band->right_k.end(), 0);
  for (int k = 0; k < num_d; ++k) {
    const uint16_t* v = &band->vertical[static_cast<size_t>(k) * span];
    uint16_t* __restrict__ cost = &band->costs[static_cast<size_t>(k) * width];
    // window[x] holds the sum of `run` columns from x, valid for x + run <= span.
    const uint16_t* window = v;
    int run = 1, offset = 0;
    bool started = false;
    uint16_t* buffers[2] = {band->doubled.data(), band->scratch.data()};
    int next = 0;
    for (int bit = 1; bit <= band->block; bit <<= 1) {
      if (band->block & bit) {
        const uint16_t* __restrict__ w = window + offset;
        if (!started) {
          for (int x = 0; x < width; ++x) cost[x] = w[x];
          started = true;
        } else {
          for (int x = 0; x < width; ++x) cost[x] = static_cast<uint16_t>(cost[x] + w[x]);
        }
        offset += bit;
      }
      if ((bit << 1) > band->block) break;
      uint16_t* __restrict__ wider = buffers[next];
      next ^= 1;
      const int valid = span - 2 * run + 1;
      for (int x = 0; x < valid; ++x) wider[x] = static_cast<uint16_t>(window[x] + window[x + run]);
      window = wider;
      run *= 2;
    }
    uint16_t* __restrict__ b = band->best.data();
    uint16_t* __restrict__ bk = band->best_k.data();
    uint16_t* __restrict__ rb = band->right_best.data() + num_d - k;
    uint16_t* __restrict__ rk = band->right_k.data() + num_d - k;
    const uint16_t kk = static_cast<uint16_t>(k);
    for (int x = 0; x < width; ++x) {
      const uint16_t c = cost[x];
      const bool better = c < b[x];
      b[x] = better ? c : b[x];
      bk[x] = better ? kk : bk[x];
    }
    for (int x = 0; x < width; ++x) {
      const uint16_t c = cost[x];
      const bool better = c < rb[x];
      rb[x] = better ? c : rb[x];
      rk[x] = better ? kk : rk[x];
    }
  }
  for (int k = 0; k < num_d; ++k) {
    const uint16_t* __restrict__ cost = &band->costs[static_cast<size_t>(k) * width];
    const uint16_t* __restrict__ bk = band->best_k.data();
    uint16_t* __restrict__ s = band->second.data();
    // |best_k - k| > 1 as one unsigned 16-bit comparison and a mask (so the loop vectorises).
    const uint16_t k_minus_one = static_cast<uint16_t>(k - 1);
    for (int x = 0; x < width; ++x) {
      const uint16_t from_neighbour = static_cast<uint16_t>(bk[x] - k_minus_one);
      const uint16_t neighbour = static_cast<uint16_t>(-static_cast<int16_t>(from_neighbour <= 2));
      const uint16_t candidate = static_cast<uint16_t>(cost[x] | neighbour);  // all ones: none
      s[x] = s[x] < candidate ? s[x] : candidate;
    }
  }
}

// A row's disparities from its winners (SadRowWinners, the texture sums and the gathered costs
// beside each winner): winner takes all where the block reaches into the strip, the winner is
// not at the range's ends, the block has texture (its mean |gradient| at least min_texture), the
// second best is `uniqueness` times worse and the right pixel's winner agrees within
// max_left_right; then a parabola through the three costs. NaN and 0 elsewhere. Branch-free, so
// the loop vectorises.
PALLET_VECTOR_CLONES
void SadRowResult(const SadBand& band, int first_reaching, int min_d, float per_pixel,
                  float min_texture, float uniqueness, int max_left_right,
                  float* __restrict__ d_out, uint8_t* __restrict__ v_out) {
  const int width = band.width, num_d = band.num_d;
  const uint16_t* __restrict__ best = band.best.data();
  const uint16_t* __restrict__ second = band.second.data();
  const uint16_t* __restrict__ best_k = band.best_k.data();
  const uint16_t* __restrict__ before = band.before.data();
  const uint16_t* __restrict__ after = band.after.data();
  const uint16_t* __restrict__ right_k = band.right_of_winner.data();
  const uint16_t* __restrict__ texture = band.texture.data();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < width; ++x) {
    const int k = best_k[x];
    const int agreement = right_k[x] - k;
    const int ok = (x >= first_reaching) & (k > 0) & (k < num_d - 1) &
                   (static_cast<float>(texture[x]) * per_pixel >= min_texture) &
                   (second[x] >= best[x] * uniqueness) & (agreement <= max_left_right) &
                   (agreement >= -max_left_right);
    const float a = before[x], c = best[x], e = after[x];
    const float denominator = a - 2 * c + e;
    const bool curved = denominator > 0;
    // Divided for every pixel (by 1 where flat), then chosen: a division no branch guards.
    const float ratio = 0.5f * (a - e) / (curved ? denominator : 1.0f);
    const float offset = curved ? ratio : 0.0f;
    const float value = static_cast<float>(min_d + k) + std::clamp(offset, -0.5f, 0.5f);
    d_out[x] = ok ? value : nan;
    v_out[x] = static_cast<uint8_t>(-ok);
  }
}

// Row of grey levels rounded to 8 bits (half to even, saturated; NaN to 0), as convertTo to
// CV_8U rounds.
PALLET_VECTOR_CLONES
void RoundRow(const float* __restrict__ in, int n, float scale, uint8_t* __restrict__ out) {
  for (int x = 0; x < n; ++x) {
    const float clamped = std::min(255.0f, std::max(0.0f, in[x] * scale));  // NaN: 0
    out[x] = static_cast<uint8_t>(static_cast<int32_t>(std::nearbyint(clamped)));
  }
}

// The prefilter's row: the x gradient of the 3x3 Sobel kernel on rows up, mid, down (the row's
// end columns replicated), clamped to +-cap and offset by cap + 1. `smooth` holds n + 2 values.
PALLET_VECTOR_CLONES
void SobelRow(const uint8_t* __restrict__ up, const uint8_t* __restrict__ mid,
              const uint8_t* __restrict__ down, int n, int cap, int16_t* __restrict__ smooth,
              uint8_t* __restrict__ out) {
  for (int x = 0; x < n; ++x) smooth[x + 1] = static_cast<int16_t>(up[x] + 2 * mid[x] + down[x]);
  smooth[0] = smooth[1];
  smooth[n + 1] = smooth[n];
  const int16_t low = static_cast<int16_t>(-cap), high = static_cast<int16_t>(cap);
  for (int x = 0; x < n; ++x) {
    const int16_t g = static_cast<int16_t>(smooth[x + 2] - smooth[x]);
    out[x] = static_cast<uint8_t>(std::min(high, std::max(low, g)) + cap + 1);
  }
}

// MatchGradientSad's prefilter of a strip (CV_32F, grey levels times `scale` on the 8-bit scale):
// the x gradient of its 8-bit grey levels (the 3x3 Sobel response, the strip's border
// replicated), clamped to +-cap and offset to 1 .. 2 cap + 1, framed by `frame` (top, bottom,
// left, right) of cap + 1, a zero gradient. One pass, three rounded rows at a time.
cv::Mat GradientPrefilter(const cv::Mat& strip, double scale, int cap, const cv::Vec4i& frame) {
  const int rows = strip.rows, cols = strip.cols;
  const uint8_t flat = static_cast<uint8_t>(cap + 1);
  cv::Mat padded(rows + frame[0] + frame[1], cols + frame[2] + frame[3], CV_8U);
  padded.rowRange(0, frame[0]).setTo(flat);
  padded.rowRange(frame[0] + rows, padded.rows).setTo(flat);
  std::vector<uint8_t> grey(3 * static_cast<size_t>(cols));
  std::vector<int16_t> smooth(static_cast<size_t>(cols) + 2);
  auto grey_row = [&](int y) { return &grey[static_cast<size_t>(y % 3) * cols]; };
  const float s = static_cast<float>(scale);
  RoundRow(strip.ptr<float>(0), cols, s, grey_row(0));
  if (rows > 1) RoundRow(strip.ptr<float>(1), cols, s, grey_row(1));
  for (int y = 0; y < rows; ++y) {
    uint8_t* out = padded.ptr<uint8_t>(frame[0] + y);
    std::fill(out, out + frame[2], flat);
    std::fill(out + frame[2] + cols, out + padded.cols, flat);
    SobelRow(grey_row(std::max(y - 1, 0)), grey_row(y), grey_row(std::min(y + 1, rows - 1)), cols,
             cap, smooth.data(), out + frame[2]);
    // Row y - 1's slot, no longer read, takes row y + 2.
    if (y + 2 < rows) RoundRow(strip.ptr<float>(y + 2), cols, s, grey_row(y + 2));
  }
  return padded;
}

// Block matching by sums of absolute differences of x gradients (clamped like StereoBM's
// prefilter) over the disparities [min_d, min_d + num_d) only: winner takes all with a
// uniqueness ratio, a left-right check and a parabola through the three costs around the
// winner. `left` and `right` are strips (CV_32F; `scale` takes their grey levels to the 8-bit
// scale) and `out` the region of the strip to match; returns disparities (CV_32F, NaN where
// invalid) of out's size. The disparity is the outer loop of the kernels above, and the range
// need not be a multiple of 16 as StereoBM's is.
void MatchGradientSad(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                      double scale, int min_d, int num_d, const cv::Rect& out, cv::Mat* disparity,
                      cv::Mat* valid) {
  constexpr int kCap = 31;
  constexpr uint8_t kFlat = kCap + 1;  // a zero gradient
  const int r = o.block_size_px / 2;
  const int block = 2 * r + 1;
  // x gradients, clamped and offset to 1 .. 2 kCap + 1, padded so that every block at every
  // disparity reads inside: the left one by r all round, the right one by r and, on the left,
  // by the largest disparity too. Padding is a zero gradient.
  const int width = out.width;
  const int span = width + 2 * r;  // the columns of the vertical sums: out's and a block's reach
  // The two images side by side.
  cv::Mat gl, gr;
  SideBySide(
      [&] {
        gl = GradientPrefilter(left, scale, kCap, {r, r, r, r});
      },
      [&] {
        gr = GradientPrefilter(right, scale, kCap, {r, r, min_d + num_d + r, r});
      });
  disparity->create(out.size(), CV_32F);
  valid->create(out.size(), CV_8U);
  const float uniqueness = 1.0f + o.uniqueness_ratio_percent / 100.0f;
  // The texture: the block's mean |gradient| (prefilter units), from its sum.
  const float min_texture = static_cast<float>(o.min_texture);
  const float per_pixel = static_cast<float>(1.0 / (block * block));
  const int max_left_right = o.left_right_max_diff_px;
  // The first column whose block at the largest disparity lies in the strip.
  const int first_reaching = r + min_d + num_d - 1 - out.x;
  const int bands = std::max(1, std::min(cv::getNumThreads(), out.height / 32));
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
    SadBand sad(num_d, span, width, block);
    for (int b = range.start; b < range.end; ++b) {
      const int y_begin = out.height * b / bands, y_end = out.height * (b + 1) / bands;
      std::fill(sad.vertical.begin(), sad.vertical.end(), 0);
      std::fill(sad.texture_vertical.begin(), sad.texture_vertical.end(), 0);
      // Padded row out.y + y is the top row of output row y's block.
      auto left_row = [&](int p) { return gl.ptr<uint8_t>(p) + out.x; };
      auto right_row = [&](int p) { return gr.ptr<uint8_t>(p) + out.x; };
      for (int i = 0; i < block; ++i) {
        const int p = out.y + y_begin + i;
        SadPutRow(&sad, left_row(p), right_row(p), i, false);
        SlideTextureRows(left_row(p), nullptr, span, kFlat, sad.texture_vertical.data());
      }
      for (int y = y_begin; y < y_end; ++y) {
        SadRowWinners(&sad);
        float* d_out = disparity->ptr<float>(y);
        uint8_t* v_out = valid->ptr<uint8_t>(y);
        BoxRow(sad.texture_vertical.data(), width, block, sad.texture.data());
        // The costs beside each winner and its right pixel's winner, gathered (at an index kept
        // inside the range), then every pixel's verdict at once.
        for (int x = 0; x < width; ++x) {
          const int k = sad.best_k[x];
          const int inner = std::clamp(k, 1, num_d - 2);
          sad.before[x] = sad.costs[static_cast<size_t>(inner - 1) * width + x];
          sad.after[x] = sad.costs[static_cast<size_t>(inner + 1) * width + x];
          sad.right_of_winner[x] = sad.right_k[x - k + num_d];
        }
        SadRowResult(sad, first_reaching, min_d, per_pixel, min_texture, uniqueness, max_left_right,
                     d_out, v_out);
        // Slide the block down a row: the incoming row takes the leaving row's slot.
        if (y + 1 < y_end) {
          const int p = out.y + y + block;
          SadPutRow(&sad, left_row(p), right_row(p), (y - y_begin) % block, true);
          SlideTextureRows(left_row(p), left_row(out.y + y), span, kFlat,
                           sad.texture_vertical.data());
        }
      }
    }
  });
}

// The six per-pixel products of Validate for one row, each into its own plane p0 .. p5: with the
// mask m (1 where valid, else 0), m, m l, m w, m l^2, m w^2, m l w.
PALLET_VECTOR_CLONES
void WindowProducts(const float* __restrict__ m, const float* __restrict__ l,
                    const float* __restrict__ w, int n, float* __restrict__ p0,
                    float* __restrict__ p1, float* __restrict__ p2, float* __restrict__ p3,
                    float* __restrict__ p4, float* __restrict__ p5) {
  for (int x = 0; x < n; ++x) {
    const float mask = m[x], ml = mask * l[x], mw = mask * w[x];
    p0[x] = mask;
    p1[x] = ml;
    p2[x] = mw;
    p3[x] = ml * l[x];
    p4[x] = mw * w[x];
    p5[x] = ml * w[x];
  }
}

// The running sums over the window's rows: sum[x] += in[x] - out[x] (either may be null: a row
// entering or leaving alone), and their float copy.
PALLET_VECTOR_CLONES
void SlideRows(const float* __restrict__ in, const float* __restrict__ out, int n,
               double* __restrict__ sum, float* __restrict__ copy) {
  if (in && out) {
    for (int x = 0; x < n; ++x) sum[x] += static_cast<double>(in[x]) - static_cast<double>(out[x]);
  } else if (in) {
    for (int x = 0; x < n; ++x) sum[x] += static_cast<double>(in[x]);
  } else if (out) {
    for (int x = 0; x < n; ++x) sum[x] -= static_cast<double>(out[x]);
  }
  for (int x = 0; x < n; ++x) copy[x] = static_cast<float>(sum[x]);
}

// sum[x] = in[x] + ... + in[x + kSize - 1], for x in [0, n): each sum in a register.
template <int kSize>
__attribute__((always_inline)) inline void SumRunsOf(const float* __restrict__ in, int n,
                                                     float* __restrict__ sum) {
  for (int x = 0; x < n; ++x) {
    float s = in[x];
#pragma GCC unroll 16
    for (int i = 1; i < kSize; ++i) s += in[x + i];
    sum[x] = s;
  }
}

// The same for any size (the usual refine windows unrolled).
PALLET_VECTOR_CLONES
void SumRuns(const float* __restrict__ in, int size, int n, float* __restrict__ sum) {
  switch (size) {
    case 5:
      return SumRunsOf<5>(in, n, sum);
    case 7:
      return SumRunsOf<7>(in, n, sum);
    case 9:
      return SumRunsOf<9>(in, n, sum);
    case 11:
      return SumRunsOf<11>(in, n, sum);
    default:
      break;
  }
  for (int x = 0; x < n; ++x) sum[x] = in[x];
  for (int i = 1; i < size; ++i) {
    const float* __restrict__ shifted = in + i;
    for (int x = 0; x < n; ++x) sum[x] += shifted[x];
  }
}

// A row of the search window's output: the disparity where valid, else NaN, and the validity.
PALLET_VECTOR_CLONES
void WindowRow(const float* __restrict__ d, const uint8_t* __restrict__ v, int n,
               float* __restrict__ out_d, uint8_t* __restrict__ out_v) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < n; ++x) {
    out_d[x] = v[x] ? d[x] : nan;
    out_v[x] = v[x];
  }
}

// Keeps the valid pixels of `keep` (a rectangle of the work area: only those are decided) whose
// window matches at their disparity: ZNCC over the valid pixels of the refine window, from six
// masked products summed over the window (by rows, then along the row); writes `keep`'s part to
// the map (NaN where invalid). `keep`'s rows are done in two bands side by side; each band reads
// the window's reach of rows beyond it.
// A window whose ZNCC is below min_zncc is kept still when the two images agree within their
// noise (NoiseModel): the left window's variance left unexplained by the warped right one at most
// max_noise_residual_ratio times the pair's noise variance, and each window's variance at least
// min_noise_signal_ratio times its noise variance (a flat void has none beyond its noise): low
// contrast lowers ZNCC without making the match wrong.
void Validate(const DisparityOptions& o, const WorkArea& area, const cv::Mat& disparity,
              const cv::Rect& keep, const NoiseModel& noise, const cv::Mat& coarse, cv::Mat* valid,
              DisparityMap* map) {
  cv::Mat mask;  // 1 where valid on entry
  valid->convertTo(mask, CV_32F, 1.0 / 255.0);
  // Fresh images (a caller may still hold the last call's).
  map->valid = cv::Mat(keep.size(), CV_8U);
  map->disparity_px = cv::Mat(keep.size(), CV_32F);
  const int size = o.refine_window_px, reach = size / 2;
  const int rows = valid->rows, cols = valid->cols;
  const int bands = keep.height >= 64 ? 2 : 1;
  const float min_var = static_cast<float>(o.min_window_stddev * o.min_window_stddev);
  const float min_zncc = static_cast<float>(o.min_zncc);
  const float min_signal = static_cast<float>(o.min_noise_signal_ratio);
  // The residual of a correct match holds both images' noise: twice the variance.
  const float max_residual = static_cast<float>(2.0 * o.max_noise_residual_ratio);
  const bool has_coarse = !coarse.empty();
  const bool has_noise = o.noise_consistent_validation;
  const float coarse_agreement = static_cast<float>(o.coarse_agreement_px);
  constexpr int kPlanes = 6;
  // Columns summed over rows: those of `keep` and the window's reach, with zeros beyond the
  // work area (padded by reach on both sides).
  const int c0 = keep.x - reach, padded = keep.width + 2 * reach;
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& range) {
    // The products of the rows in the running sums and of the row entering them.
    std::vector<float> ring(static_cast<size_t>(size + 1) * kPlanes * cols), warped(cols);
    std::vector<double> running(static_cast<size_t>(kPlanes) * cols);
    std::vector<float> column(static_cast<size_t>(kPlanes) * padded, 0.0f);
    std::vector<float> box(static_cast<size_t>(kPlanes) * keep.width);
    for (int band = range.start; band < range.end; ++band) {
      const int y0 = keep.y + keep.height * band / bands;
      const int y1 = keep.y + keep.height * (band + 1) / bands;
      auto slot = [&](int y) {
        return &ring[static_cast<size_t>(y % (size + 1)) * kPlanes * cols];
      };
      // Columns of the running sums copied to `column` (its padding stays 0).
      const int x_begin = std::max(0, c0), x_end = std::min(cols, c0 + padded);
      std::fill(running.begin(), running.end(), 0.0);
      int first_in = std::max(0, y0 - reach), end_in = first_in;  // rows [first_in, end_in) summed
      auto slide = [&](const float* in, const float* out) {
        for (int c = 0; c < kPlanes; ++c) {
          SlideRows(in ? in + c * cols + x_begin : nullptr,
                    out ? out + c * cols + x_begin : nullptr, x_end - x_begin,
                    &running[static_cast<size_t>(c) * cols + x_begin],
                    &column[static_cast<size_t>(c) * padded + (x_begin - c0)]);
        }
      };
      for (int y = y0; y < y1; ++y) {
        const int r0 = std::max(0, y - reach), r1 = std::min(rows, y + reach + 1);
        for (; end_in < r1; ++end_in) {
          float* in = slot(end_in);
          WarpRightRow(area, disparity.ptr<float>(end_in), end_in, warped.data());
          WindowProducts(mask.ptr<float>(end_in), area.left.ptr<float>(end_in), warped.data(), cols,
                         in, in + cols, in + 2 * cols, in + 3 * cols, in + 4 * cols, in + 5 * cols);
          const bool leaving = first_in < r0;
          slide(in, leaving ? slot(first_in) : nullptr);
          if (leaving) ++first_in;
        }
        for (; first_in < r0; ++first_in) slide(nullptr, slot(first_in));
        for (int c = 0; c < kPlanes; ++c) {
          SumRuns(&column[static_cast<size_t>(c) * padded], size, keep.width,
                  &box[static_cast<size_t>(c) * keep.width]);
        }
        uint8_t* v = valid->ptr<uint8_t>(y) + keep.x;
        const float* d_row = disparity.ptr<float>(y) + keep.x;
        const float* coarse_row = has_coarse ? coarse.ptr<float>(y) + keep.x : nullptr;
        for (int x = 0; x < keep.width; ++x) {
          if (!v[x]) continue;
          const float n = box[x], inverse = 1.0f / (n + 1e-6f);
          const float mean_l = box[keep.width + x] * inverse;
          const float mean_w = box[2 * keep.width + x] * inverse;
          const float var_l = box[3 * keep.width + x] * inverse - mean_l * mean_l;
          const float var_w = box[4 * keep.width + x] * inverse - mean_w * mean_w;
          const float cov = box[5 * keep.width + x] * inverse - mean_l * mean_w;
          const bool enough = n >= o.arm_min_samples;
          const bool textured = var_l > min_var && var_w > min_var && enough;
          if (textured && cov / std::sqrt(var_l * var_w) >= min_zncc) continue;
          // Without the noise model, "not flat" is the texture check alone.
          const float s2 = has_noise ? noise.At(mean_l) : 0.0f;
          const bool signal_l = has_noise ? var_l >= min_signal * s2 : textured;
          const float unexplained = var_l - cov * cov / std::max(var_w, 1e-6f);
          const bool consistent = has_noise && enough && cov > 0.0f && signal_l &&
                                  var_w >= min_signal * s2 && unexplained <= max_residual * s2;
          // The coarse level validated its own disparity on windows four times as large.
          // (Not a flat void, such as the shadow along a pocket's edge, which it may have
          // fattened into.)
          const bool coarse_agrees =
              has_coarse && signal_l && std::abs(d_row[x] - coarse_row[x]) <= coarse_agreement;
          if (!consistent && !coarse_agrees) v[x] = 0;
        }
        WindowRow(disparity.ptr<float>(y) + keep.x, v, keep.width,
                  map->disparity_px.ptr<float>(y - keep.y), map->valid.ptr<uint8_t>(y - keep.y));
      }
    }
  });
}

// Keeps the pixels of `keep` (0 or 255) that lie in [lowest, highest]: the rest invalid (and NaN).
PALLET_VECTOR_CLONES
void KeepInRange(const uint8_t* __restrict__ keep, int n, float lowest, float highest,
                 float* __restrict__ d, uint8_t* __restrict__ v) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < n; ++x) {
    const float value = d[x];
    // Invalid pixels are NaN, which no comparison keeps; 0/1 in ints and a mask, so the loop
    // vectorises.
    const int inside = (value >= lowest) & (value <= highest) & (keep[x] >> 7);
    v[x] = static_cast<uint8_t>(v[x] & -inside);
    d[x] = inside ? value : nan;
  }
}

// Cleans the matcher's output: with `speckles`, removes the connected regions of at most
// speckle_window_px valid pixels whose neighbours differ by at most speckle_range_px, compared in
// 1/16 px as StereoBM's filter and cv::filterSpeckles compare (with 1/16 px that also takes out
// slanted surfaces such as the pockets' side walls, whose pixels would otherwise pull the face's
// tile planes at the pockets' edges); and every disparity outside [lowest, highest]. The two
// halves of the rows are done side by side; a region that crosses the middle counts as two.
void CleanMatches(const DisparityOptions& o, bool speckles, float lowest, float highest,
                  cv::Mat* disparity, cv::Mat* valid) {
  speckles = speckles && o.speckle_window_px > 0;
  const int range = static_cast<int>(std::lround(16.0 * o.speckle_range_px));
  const int halves = disparity->rows >= 64 ? 2 : 1;
  cv::parallel_for_(cv::Range(0, halves), [&](const cv::Range& span) {
    for (int half = span.start; half < span.end; ++half) {
      const int y0 = disparity->rows * half / halves, y1 = disparity->rows * (half + 1) / halves;
      const cv::Rect rows(0, y0, disparity->cols, y1 - y0);
      cv::Mat keep(rows.size(), CV_8U, cv::Scalar(255));
      if (speckles) {
        detail::LabelSpeckles((*disparity)(rows), (*valid)(rows), o.speckle_window_px, range,
                              &keep);
      }
      for (int y = 0; y < rows.height; ++y) {
        KeepInRange(keep.ptr<uint8_t>(y), rows.width, lowest, highest,
                    disparity->ptr<float>(y0 + y), valid->ptr<uint8_t>(y0 + y));
      }
    }
  });
}

// The largest grey level of an image (CV_32F) and the mean and spread of its grey levels.
struct GreyStats {
  double max = 0, mean = 0, stddev = 0;
};

// Eight floats as one value (GCC's and Clang's vector extension): the compiler does not
// vectorise a float maximum or sum over a loop itself (that would reorder the operations).
typedef float Float8 __attribute__((vector_size(32)));

// One row's part of GreyStats, in eight lanes each: lanes[0..7] the maxima, [8..15] the sums,
// [16..23] the sums of squares, which the row adds to.
PALLET_VECTOR_CLONES
void AddRowStats(const float* __restrict__ p, int n, float* __restrict__ lanes) {
  Float8 top, sum, sum_sq;
  std::memcpy(&top, lanes, sizeof(Float8));
  std::memcpy(&sum, lanes + 8, sizeof(Float8));
  std::memcpy(&sum_sq, lanes + 16, sizeof(Float8));
  const int whole = n / 8 * 8;
  for (int x = 0; x < whole; x += 8) {
    Float8 v;
    std::memcpy(&v, p + x, sizeof(Float8));
    top = top < v ? v : top;
    sum += v;
    sum_sq += v * v;
  }
  for (int x = whole; x < n; ++x) {
    top[0] = top[0] < p[x] ? p[x] : top[0];
    sum[0] += p[x];
    sum_sq[0] += p[x] * p[x];
  }
  std::memcpy(lanes, &top, sizeof(Float8));
  std::memcpy(lanes + 8, &sum, sizeof(Float8));
  std::memcpy(lanes + 16, &sum_sq, sizeof(Float8));
}

GreyStats Stats(const cv::Mat& image) {
  double top = -std::numeric_limits<double>::infinity(), sum = 0, sum_sq = 0;
  for (int y = 0; y < image.rows; ++y) {
    // A row's sums in float (at most a few thousand grey levels of 16 bits), the image's in double.
    float lanes[24];
    std::fill(lanes, lanes + 8, -std::numeric_limits<float>::infinity());
    std::fill(lanes + 8, lanes + 24, 0.0f);
    AddRowStats(image.ptr<float>(y), image.cols, lanes);
    for (int i = 0; i < 8; ++i) {
      top = std::max(top, static_cast<double>(lanes[i]));
      sum += lanes[8 + i];
      sum_sq += lanes[16 + i];
    }
  }
  GreyStats stats;
  const double n = static_cast<double>(image.total());
  stats.max = top;
  stats.mean = sum / n;
  stats.stddev = std::sqrt(std::max(0.0, sum_sq / n - stats.mean * stats.mean));
  return stats;
}

// How far the work area reaches beyond the search window.
int WorkMargin(const DisparityOptions& o) {
  return std::max(o.refine_window_px / 2, o.arm_max_length_px) + 1;
}

// The side of the box around a pixel over which the full-size level's valid share decides
// whether the coarse level may seed it (a few blocks' width).
constexpr int kCoarseDensityPx = 15;

// The coarse level's options: the same settings one level fewer, without the sub-pixel
// refinement, the growing and the plane completion (the full-size level refines what the coarse
// one seeds; its fattening check and validation stay).
DisparityOptions CoarseOptions(const DisparityOptions& o) {
  DisparityOptions c = o;
  c.coarse_levels = o.coarse_levels - 1;
  c.subpixel_refinement = false;
  c.grow_iterations = 0;
  c.completion.enabled = false;  // the coarse level seeds matches, not planes
  return c;
}

cv::Rect HalfRect(const cv::Rect& r) {
  return cv::Rect(cv::Point(r.x / 2, r.y / 2), cv::Point((r.br().x + 1) / 2, (r.br().y + 1) / 2));
}

// The coarse level's disparities for the work area `work` (image coordinates) at full size:
// twice the disparity of the coarse pixel that holds each pixel, NaN where that one is invalid
// (or the coarse level could not run: its window black or textureless at that size).
cv::Mat CoarseDisparity(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                        const SearchWindow& window, const cv::Rect& work) {
  const DisparityOptions c = CoarseOptions(o);
  const cv::Size half(left.cols / 2, left.rows / 2);
  SearchWindow w = window;
  w.roi_px = HalfRect(window.roi_px) & cv::Rect(cv::Point(0, 0), half);
  w.min_disparity_px = window.min_disparity_px / 2;
  w.max_disparity_px = window.max_disparity_px / 2;
  cv::Mat out(work.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  if (w.roi_px.area() == 0) return out;
  // Only the rows the coarse level reads are made (the rest stays as allocated, unread).
  const cv::Range rows = RowsRead(c, w.roi_px, half.height);
  cv::Mat half_left(half, CV_32F), half_right(half, CV_32F);
  const cv::Rect fine(0, 2 * rows.start, 2 * half.width, 2 * rows.size());
  const cv::Rect coarse(0, rows.start, half.width, rows.size());
  SideBySide(
      [&] { cv::resize(left(fine), half_left(coarse), coarse.size(), 0, 0, cv::INTER_AREA); },
      [&] { cv::resize(right(fine), half_right(coarse), coarse.size(), 0, 0, cv::INTER_AREA); });
  DisparityMap map;
  std::string error;
  if (!ComputeDisparity(c, half_left, half_right, w, &map, &error)) return out;
  // A coarse pixel is used where its 3 x 3 neighbours are all valid and within
  // coarse_smoothness_px (at full size) of each other: a coarse block blurs depth edges and
  // slanted surfaces (a pocket's walls, the deck's underside seen edge-on) into its neighbours,
  // but not a face.
  const cv::Rect& roi = map.roi_px;
  const cv::Mat& d = map.disparity_px;
  cv::Mat lo, hi;
  cv::erode(d, lo, cv::Mat::ones(3, 3, CV_8U), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
            cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  cv::dilate(d, hi, cv::Mat::ones(3, 3, CV_8U), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
             cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  // (Whether NaN takes part in a float minimum is not defined: the valid mask is eroded on its
  // own.)
  cv::Mat all_valid = d == d;
  cv::erode(all_valid, all_valid, cv::Mat::ones(3, 3, CV_8U), cv::Point(-1, -1), 1,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  const float smooth = static_cast<float>(o.coarse_smoothness_px / 2);
  for (int y = 0; y < work.height; ++y) {
    const int cy = (work.y + y) / 2 - roi.y;
    if (cy < 0 || cy >= roi.height) continue;
    const float* dr = d.ptr<float>(cy);
    const float* lr = lo.ptr<float>(cy);
    const float* hr = hi.ptr<float>(cy);
    const uint8_t* ok = all_valid.ptr<uint8_t>(cy);
    float* o_row = out.ptr<float>(y);
    for (int x = 0; x < work.width; ++x) {
      const int cx = (work.x + x) / 2 - roi.x;
      if (cx >= 0 && cx < roi.width && ok[cx] && hr[cx] - lr[cx] <= smooth) {
        o_row[x] = 2.0f * dr[cx];
      }
    }
  }
  return out;
}

}  // namespace

cv::Range RowsRead(const DisparityOptions& o, const cv::Rect& roi, int image_rows) {
  const int reach = WorkMargin(o) + o.block_size_px / 2 + 1;
  cv::Range rows(std::max(0, roi.y - reach), std::min(image_rows, roi.br().y + reach));
  if (o.coarse_levels > 0) {  // the rows the coarse level reads, at full size
    const cv::Range coarse = RowsRead(CoarseOptions(o), HalfRect(roi), image_rows / 2);
    rows.start = std::min(rows.start, 2 * coarse.start);
    rows.end = std::max(rows.end, std::min(image_rows, 2 * coarse.end));
  }
  return rows;
}

void DisparityOptions::Check() const {
  Require(match_row_step == 1 || match_row_step == 2, kDisparity, "match_row_step must be 1 or 2");
  Require(match_row_step == 1 || matcher != Matcher::kGradientSad, kDisparity,
          "match_row_step 2 is for the OpenCV matchers (kBlockMatching, kSemiGlobal)");
  Require(block_size_px >= 5 && block_size_px <= 21 && block_size_px % 2 == 1, kDisparity,
          "block_size_px must be odd, 5..21");
  Require(uniqueness_ratio_percent >= 0 && uniqueness_ratio_percent <= 100, kDisparity,
          "uniqueness_ratio_percent must be 0..100");
  Require(min_texture >= 0, kDisparity, "min_texture must be >= 0");
  Require(speckle_window_px >= 0 && speckle_range_px >= 0, kDisparity,
          "speckle settings must be >= 0");
  Require(left_right_max_diff_px >= 0 && left_right_max_diff_px <= 16, kDisparity,
          "left_right_max_diff_px must be 0..16");
  Require(refine_window_px >= 3 && refine_window_px % 2 == 1, kDisparity,
          "refine_window_px must be odd, >= 3");
  Require(tile_size_px >= 4 && tile_size_px <= 128, kDisparity, "tile_size_px must be 4..128");
  Require(plane_inlier_px > 0 && min_plane_pixels >= 3, kDisparity, "plane settings out of range");
  Require(refine_iterations >= 0 && refine_iterations <= 20, kDisparity,
          "refine_iterations must be 0..20");
  Require(min_zncc > -1 && min_zncc < 1, kDisparity, "min_zncc must be in (-1, 1)");
  Require(arm_relative_threshold > 0 && arm_min_threshold >= 0 && arm_max_length_px >= 1 &&
              arm_min_samples >= 3 && grow_iterations >= 0 && grow_iterations <= 255,
          kDisparity, "arm settings out of range");
  Require(grow_noise_min_samples >= 3, kDisparity, "grow_noise_min_samples must be >= 3");
  Require(min_window_stddev >= 0, kDisparity, "min_window_stddev must be >= 0");
  Require(std::isfinite(min_search_window_stddev_grey) && min_search_window_stddev_grey >= 0,
          kDisparity, "min_search_window_stddev_grey must be >= 0");
  Require(coarse_levels >= 0 && coarse_levels <= 3, kDisparity, "coarse_levels must be 0..3");
  Require(coarse_agreement_px > 0 && coarse_smoothness_px > 0, kDisparity,
          "coarse_agreement_px and coarse_smoothness_px must be > 0");
  Require(coarse_max_fine_share > 0 && coarse_max_fine_share <= 1, kDisparity,
          "coarse_max_fine_share must be in (0, 1]");
  Require(min_noise_signal_ratio >= 1 && max_noise_residual_ratio > 0, kDisparity,
          "min_noise_signal_ratio must be >= 1 and max_noise_residual_ratio > 0");
  completion.Check();
}

bool ComputeDisparity(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                      const SearchWindow& window, DisparityMap* map, std::string* error) {
  o.Check();
  std::ostringstream message;
  if (left.empty() || right.empty() || left.type() != CV_32F || right.type() != CV_32F) {
    *error = "the stereo images must be single-channel float images";
    return false;
  }
  if (left.size() != right.size()) {
    message << "the left image is " << left.cols << "x" << left.rows << " but the right one is "
            << right.cols << "x" << right.rows;
    *error = message.str();
    return false;
  }
  const cv::Rect image(0, 0, left.cols, left.rows);
  const cv::Rect roi = window.roi_px;
  if ((roi & image) != roi || roi.area() == 0) {
    *error = "the search window lies outside the image";
    return false;
  }
  if (!(window.max_disparity_px > window.min_disparity_px) || !(window.min_disparity_px >= 0)) {
    *error = "the disparity range is empty or negative";
    return false;
  }
  auto start = SteadyClock::now();
  map->roi_px = roi;
  map->timings = StageTimings();

  // Only these rows of the images are read.
  const cv::Range rows = RowsRead(o, roi, left.rows);
  const cv::Rect band(0, rows.start, left.cols, rows.size());
  // Grey levels on the 8-bit scale: 16-bit input is scaled by its window's maximum.
  // (The left window's statistics and the right band's maximum side by side.)
  GreyStats window_stats, band_stats;
  SideBySide([&] { window_stats = Stats(left(roi)); }, [&] { band_stats = Stats(right(band)); });
  const double top = std::max(window_stats.max, band_stats.max);
  const double scale = top > 255.5 ? 255.0 / top : 1.0;
  const double mean = window_stats.mean, stddev = window_stats.stddev;
  if (mean * scale < 2.0) {
    message << "the search window is black (mean grey level " << mean * scale << " of 255)";
    *error = message.str();
    return false;
  }
  if (stddev * scale < o.min_search_window_stddev_grey) {
    message << "the search window is textureless (grey-level spread " << stddev * scale << ")";
    *error = message.str();
    return false;
  }

  // Block matching on a strip: the window's rows, and columns reaching left by the largest
  // disparity (the matcher leaves its first min + num disparities columns empty).
  const int r = o.block_size_px / 2;
  const int margin = WorkMargin(o);
  const int min_d = std::max(0, static_cast<int>(std::floor(window.min_disparity_px)) - 1);
  const int num_d =
      16 * ((static_cast<int>(std::ceil(window.max_disparity_px)) + 1 - min_d + 15) / 16);
  const cv::Rect work =
      cv::Rect(roi.x - margin, roi.y - margin, roi.width + 2 * margin, roi.height + 2 * margin) &
      image;
  const cv::Rect strip = cv::Rect(cv::Point(work.x - (min_d + num_d) - r - 1, work.y - r - 1),
                                  cv::Point(work.br().x + r + 1, work.br().y + r + 1)) &
                         image;
  map->timings.Add("prepare", MsSince(start));
  start = SteadyClock::now();
  const cv::Rect work_in_strip = work - strip.tl();
  cv::Mat disparity, valid;
  if (o.matcher == DisparityOptions::Matcher::kGradientSad) {
    // The exact range, with the pixel of slack at each end that a winner must not sit on.
    const int sad_num_d = static_cast<int>(std::ceil(window.max_disparity_px)) + 2 - min_d;
    MatchGradientSad(o, left(strip), right(strip), scale, min_d, sad_num_d, work_in_strip,
                     &disparity, &valid);
  } else {
    cv::Mat full_left8, full_right8;
    left(strip).convertTo(full_left8, CV_8U, scale);
    right(strip).convertTo(full_right8, CV_8U, scale);
    // Every match_row_step-th row only (views with a longer row step): rectified rows stay
    // epipolar lines, and the refinement after this works on every row.
    const int row_step = o.match_row_step;
    const cv::Mat left8(full_left8.rows / row_step, full_left8.cols, CV_8U, full_left8.data,
                        full_left8.step * row_step);
    const cv::Mat right8(full_right8.rows / row_step, full_right8.cols, CV_8U, full_right8.data,
                         full_right8.step * row_step);
    // OpenCV's matchers run one thread on a window this small: match the top and the bottom
    // half of the strip side by side (each with the block's reach of rows beyond its half).
    cv::Mat disparity16(left8.size(), CV_16S);
    const int halves = left8.rows >= 64 ? 2 : 1;
    cv::parallel_for_(cv::Range(0, halves), [&](const cv::Range& range) {
      for (int half = range.start; half < range.end; ++half) {
        const int y0 = left8.rows * half / halves, y1 = left8.rows * (half + 1) / halves;
        const cv::Rect rows = cv::Rect(0, y0 - r - 1, left8.cols, y1 - y0 + 2 * r + 2) &
                              cv::Rect(0, 0, left8.cols, left8.rows);
        cv::Mat part;
        if (o.matcher == DisparityOptions::Matcher::kBlockMatching) {
          cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(num_d, o.block_size_px);
          bm->setMinDisparity(min_d);
          bm->setUniquenessRatio(o.uniqueness_ratio_percent);
          bm->setTextureThreshold(static_cast<int>(o.min_texture));
          bm->setSpeckleWindowSize(o.speckle_window_px);
          bm->setSpeckleRange(static_cast<int>(std::lround(16.0 * o.speckle_range_px)));
          bm->setDisp12MaxDiff(o.left_right_max_diff_px);
          bm->compute(left8(rows), right8(rows), part);
        } else {
          const int p1 = 8 * o.block_size_px * o.block_size_px, p2 = 4 * p1;
          cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
              min_d, num_d, o.block_size_px, p1, p2, o.left_right_max_diff_px, 63,
              o.uniqueness_ratio_percent, o.speckle_window_px,
              // SGBM takes whole pixels (it multiplies by 16 itself), StereoBM 1/16 px.
              static_cast<int>(std::ceil(o.speckle_range_px)), cv::StereoSGBM::MODE_SGBM_3WAY);
          sgbm->compute(left8(rows), right8(rows), part);
        }
        part(cv::Rect(0, y0 - rows.y, part.cols, y1 - y0))
            .copyTo(disparity16(cv::Rect(0, y0, part.cols, y1 - y0)));
      }
    });
    disparity.create(work.size(), CV_32F);
    valid.create(work.size(), CV_8U);
    const int last_row = disparity16.rows - 1;
    for (int y = 0; y < work.height; ++y) {
      // A row between two matched rows takes their mean where both agree within a pixel.
      const int strip_y = y + work_in_strip.y;
      const int y0 = std::min(strip_y / row_step, last_row);
      const int y1 = strip_y % row_step == 0 ? y0 : std::min(y0 + 1, last_row);
      const int16_t* in0 = disparity16.ptr<int16_t>(y0) + work_in_strip.x;
      const int16_t* in1 = disparity16.ptr<int16_t>(y1) + work_in_strip.x;
      float* d = disparity.ptr<float>(y);
      uint8_t* v = valid.ptr<uint8_t>(y);
      for (int x = 0; x < work.width; ++x) {
        const bool ok =
            in0[x] >= min_d * 16 && in1[x] >= min_d * 16 && std::abs(in0[x] - in1[x]) <= 16;
        d[x] = ok ? (in0[x] + in1[x]) / 32.0f : std::numeric_limits<float>::quiet_NaN();
        v[x] = ok ? 255 : 0;
      }
    }
  }
  // The speckle filter (OpenCV's matchers have done their own), and outside the search range
  // (with a pixel's slack) is invalid.
  CleanMatches(o, o.matcher == DisparityOptions::Matcher::kGradientSad,
               static_cast<float>(window.min_disparity_px - 1.0),
               static_cast<float>(window.max_disparity_px + 1.0), &disparity, &valid);
  map->timings.Add("match", MsSince(start));

  // Coarse to fine: the pixels left invalid take the coarse level's disparity, if it has one
  // (checked for fattening at this size with the rest below).
  start = SteadyClock::now();
  cv::Mat coarse;
  if (o.coarse_levels > 0) {
    coarse = CoarseDisparity(o, left, right, window, work);
    // Only where this level found little around the pixel: a surface it matched keeps its own
    // disparities up to its edges (where a coarse block mixes the two sides).
    cv::Mat density;
    cv::boxFilter(valid, density, CV_32F, cv::Size(kCoarseDensityPx, kCoarseDensityPx),
                  cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
    const float most = static_cast<float>(255.0 * o.coarse_max_fine_share);
    // `coarse` keeps the seeds only: the validation's coarse agreement is for them alone.
    for (int y = 0; y < work.height; ++y) {
      float* c = coarse.ptr<float>(y);
      const float* share = density.ptr<float>(y);
      float* d = disparity.ptr<float>(y);
      uint8_t* v = valid.ptr<uint8_t>(y);
      for (int x = 0; x < work.width; ++x) {
        if (!v[x] && std::isfinite(c[x]) && share[x] < most) {
          d[x] = c[x];
          v[x] = 255;
        } else {
          c[x] = std::numeric_limits<float>::quiet_NaN();
        }
      }
    }
  }
  map->timings.Add("coarse", MsSince(start));

  start = SteadyClock::now();
  // The work area's rows of the right image; work is in those rows' coordinates.
  WorkArea area;
  area.work = work - band.tl();
  if (scale == 1.0) {  // 8-bit grey levels already: views, not copies
    area.left = left(work);
    area.right = right(band);
  } else {
    left(work).convertTo(area.left, CV_32F, scale);
    right(band).convertTo(area.right, CV_32F, scale);
  }
  RemoveFattening(o, area, disparity, &valid);
  map->timings.Add("edges", MsSince(start));

  start = SteadyClock::now();
  TileGrid grid;
  if (o.subpixel_refinement && o.refine_iterations > 0) {
    // The coarse level's seeds get planes of their own, so they do not pull the planes of the
    // surfaces matched at this size (which the growing step uses) at the edges where both meet.
    cv::Mat seeds_d, seeds_valid;
    // (The seeds that the edge check kept.)
    if (!coarse.empty()) seeds_valid = valid & (coarse == coarse);
    const bool seeded = !seeds_valid.empty() && cv::countNonZero(seeds_valid) > 0;
    if (seeded) {
      valid.setTo(0, seeds_valid);
      seeds_d = disparity.clone();
    }
    grid = RefineByTilePlanes(o, area, &disparity, &valid);
    if (seeded) {
      RefineByTilePlanes(o, area, &seeds_d, &seeds_valid);
      seeds_d.copyTo(disparity, seeds_valid);
      valid.setTo(255, seeds_valid);
    }
  }
  map->timings.Add("refine", MsSince(start));

  // Face pixels lost at depth edges: tried at their tile's plane nearest to their neighbours.
  start = SteadyClock::now();
  // (The noise, for the growing step's faint crosses and the validation.)
  const NoiseModel noise =
      o.noise_consistent_validation || o.grow_noise_consistent || o.completion.enabled
          ? EstimateNoise(area.left)
          : NoiseModel();
  auto hypothesis = [&grid, &o](int x, int y, float neighbours) {
    if (grid.planes.empty()) return neighbours;
    float best = std::numeric_limits<float>::quiet_NaN();
    for (const TilePlane& plane : grid.At(x, y)) {
      if (!plane.ok) continue;
      const float d = static_cast<float>(plane.At(x, y));
      if (std::abs(d - neighbours) < o.plane_inlier_px &&
          !(std::abs(best - neighbours) <= std::abs(d - neighbours))) {
        best = d;
      }
    }
    return std::isfinite(best) ? best : neighbours;
  };
  GrowValid(o, area, o.grow_noise_consistent ? &noise : nullptr, hypothesis, &disparity, &valid);
  map->timings.Add("grow", MsSince(start));

  // Keep the pixels whose window matches: ZNCC over the valid pixels of the window.
  start = SteadyClock::now();
  const cv::Rect roi_in_work = roi - work.tl();
  Validate(o, area, disparity, roi_in_work, noise, coarse, &valid, map);
  map->timings.Add("validate", MsSince(start));

  // Unmeasured pixels on the planes of their segments' measurements.
  if (o.completion.enabled) {
    start = SteadyClock::now();
    CompleteBySegmentPlanes(o.completion, area.left, roi_in_work.tl(),
                            area.right.rowRange(area.work.y, area.work.y + area.work.height),
                            area.work.x, noise, &map->disparity_px, &map->valid, &map->completed);
    map->timings.Add("complete", MsSince(start));
  }
  return true;
}

}  // namespace pallet
