// The depth stage's refinement: the cross test of a match (against the block matcher's
// fattening, and for the growing), and the tile planes that refine the disparities (Lanczos
// sampling, a photometric fit per tile, blended across tiles).
#include "disparity_stages.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/lanczos.h"
#include "../core/side_by_side.h"
#include "../core/vector_clones.h"
#include "../core/window_agreement.h"

namespace pallet::disparity_stages {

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
  // Each arm: the similar samples from the centre out, up to max_arm or the image's edge. Every
  // sample within reach is read (a fixed count, the same for most pixels), so that where an arm
  // stops is counted, not branched on.
  const int step = static_cast<int>(l.step1());
  auto arm = [&](const float* from, int stride, int reach) {
    int length = 0;
    int going = 1;
    for (int k = 1; k <= reach; ++k) {
      going &= static_cast<int>(similar(from[k * stride]));
      length += going;
    }
    return length;
  };
  const float* centre_px = l_row + x;
  const int arm_left = arm(centre_px, -1, std::min(max_arm, x));
  const int arm_right = arm(centre_px, 1, std::min(max_arm, l.cols - 1 - x));
  const int arm_up = arm(centre_px, -step, std::min(max_arm, y));
  const int arm_down = arm(centre_px, step, std::min(max_arm, l.rows - 1 - y));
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
  if (internal::Zncc(var_l, var_r, cov) >= static_cast<float>(o.min_zncc)) return true;
  if (noise == nullptr || count < o.grow_noise_min_samples) return false;
  const float s2 = noise->At(sum_l / n);
  const float min_signal = static_cast<float>(o.min_noise_signal_ratio) * s2;
  // The residual of a correct match holds both images' noise: twice the variance.
  const float max_residual = static_cast<float>(2.0 * o.max_noise_residual_ratio) * s2;
  return cov > 0.0f && var_l >= min_signal && var_r >= min_signal &&
         internal::UnexplainedVariance(var_l, var_r, cov) <= max_residual;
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
  const double huber_grey = o.refine_huber_grey;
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
      const double w = std::abs(residual) < huber_grey ? 1.0 : huber_grey / std::abs(residual);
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
// within agreement_px: the field becomes continuous across tile borders, the planes' noise averages
// down, a plane fitted on a thin sliver of a tile defers to its full neighbours, and planes
// across a depth edge (which disagree) stay apart.
void BlendTilePlanes(const TileGrid& grid, const cv::Mat& valid, float agreement_px,
                     cv::Mat* disparity) {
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
        BlendSegment(planes, count, x_begin, x_end, agreement_px, v, d);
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
  BlendTilePlanes(grid, valid, static_cast<float>(o.blend_agreement_px), disparity);
  return grid;
}

}  // namespace pallet::disparity_stages
