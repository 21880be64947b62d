// The edge alignment: the coarse pose shifted (x, y, z in the camera frame) to where the model's
// solid/void boundaries are strongest in both rectified images at once. Each edge point's
// profile across the edge is read once in each image; a shift moves every point along its
// profile, linearly in the shift, so the search over shifts only reads the profiles. The edges'
// steps add up over the whole face: a grain line along a board, or one knot, is short beside the
// face's outline and its pockets.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "locate_internal.h"

namespace pallet {

void EdgeAlignmentOptions::Check() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(search_mm) || search_mm > 100) {
    throw std::invalid_argument("edge alignment: search_mm must be in (0, 100]");
  }
  if (!positive(spacing_mm) || !positive(step_px) || step_px > 2) {
    throw std::invalid_argument(
        "edge alignment: spacing_mm must be positive and step_px in (0, 2]");
  }
  if (half_length_px < 0 || half_length_px > 20) {
    throw std::invalid_argument("edge alignment: half_length_px must be in [0, 20]");
  }
  if (!positive(depth_step_mm)) {
    throw std::invalid_argument("edge alignment: depth_step_mm must be positive");
  }
}

namespace locate {
namespace {

// A sample of a model edge: its profile across the edge (the derivative of the grey level
// towards the solid side, at offsets k * step from the coarse projection) in each image, and how
// an (x, y, z) shift in the camera frame moves it along the profile (pixels per metre).
struct EdgeSample {
  int group = 0;
  bool across_y = false;  // a horizontal edge: fixes y
  std::vector<float> left, right;
  Eigen::Vector3d left_per_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d right_per_m = Eigen::Vector3d::Zero();
};

float Bilinear(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const float* r0 = image.ptr<float>(y0);
  const float* r1 = image.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

// The derivative profile of `image` across the edge at `at` (normal g towards the solid side),
// averaged along it; empty when the profile leaves the rows read.
std::vector<float> Profile(const cv::Mat& image, cv::Range rows, const Eigen::Vector2d& at,
                           const Eigen::Vector2d& g, int half_length, double step, int n) {
  const Eigen::Vector2d tangent(-g.y(), g.x());
  const double reach = (n + 1) * step + half_length + 2;
  if (at.x() - reach < 0 || at.x() + reach >= image.cols - 1 || at.y() - reach < rows.start ||
      at.y() + reach >= rows.end - 1) {
    return {};
  }
  // Grey levels at offsets (k - 0.5) * step ... so that the derivative sits on k * step: a
  // difference over one pixel (half a pixel each way).
  const int half = std::max(1, static_cast<int>(std::lround(0.5 / step)));
  std::vector<float> grey(2 * (n + half) + 1);
  for (int k = -(n + half); k <= n + half; ++k) {
    float sum = 0.0f;
    for (int t = -half_length; t <= half_length; ++t) {
      const Eigen::Vector2d p = at + (k * step) * g + t * tangent;
      sum += Bilinear(image, p.x(), p.y());
    }
    grey[k + n + half] = sum / (2 * half_length + 1);
  }
  std::vector<float> derivative(2 * n + 1);
  for (int k = -n; k <= n; ++k) {
    derivative[k + n] = grey[k + n + 2 * half] - grey[k + n];
  }
  return derivative;
}

// Linear interpolation of a profile at offset s (pixels); 0 beyond it.
float At(const std::vector<float>& profile, double s, double step, int n) {
  const double k = s / step + n;
  const int k0 = static_cast<int>(std::floor(k));
  if (k0 < 0 || k0 + 1 >= static_cast<int>(profile.size())) return 0.0f;
  const float w = static_cast<float>(k - k0);
  return (1 - w) * profile[k0] + w * profile[k0 + 1];
}

}  // namespace

EdgeAlignment AlignFaceEdges(const EdgeAlignmentOptions& o, const PalletFace& face,
                             const Camera& camera, const cv::Mat& left, const cv::Mat& right,
                             cv::Range rows, const Pose& coarse) {
  EdgeAlignment out;
  out.camera_from_pallet = coarse;
  const double z = coarse.translation().z();
  if (!(z > 0)) return out;
  const double px_per_m = camera.f / z;
  const double search_px = o.search_mm / 1000.0 * px_per_m;
  // Profiles long enough for the largest shift of any point (a depth shift moves the outer
  // edges too: by x / z of it).
  const double reach_px = search_px * 1.6 + 2.0;
  const int n = static_cast<int>(std::ceil(reach_px / o.step_px));

  // The samples: every spacing_mm along each edge. The pockets' edges share one group (their
  // void is the pockets' inside, the same on all of them); each outer edge is its own.
  struct Seed {
    int group;
    Eigen::Vector3d q;
    Eigen::Vector2d solid;
  };
  std::vector<Seed> seeds;
  int next_group = 1;
  for (const FaceEdge& edge : face.edges) {
    const Eigen::Vector2d mid = 0.5 * (edge.a + edge.b);
    const Eigen::Vector2d void_side = mid - 0.002 * edge.solid_side;
    bool pocket = false;
    for (const FaceRect& p : face.pockets)
      pocket = pocket || p.Contains(void_side.x(), void_side.y());
    const int group = pocket ? 0 : next_group++;
    const double length = (edge.b - edge.a).norm();
    const int count = static_cast<int>(std::floor(length / (o.spacing_mm / 1000.0)));
    for (int s = 0; s < count; ++s) {
      const Eigen::Vector2d q2 = edge.a + ((s + 0.5) / count) * (edge.b - edge.a);
      seeds.push_back({group, Eigen::Vector3d(q2.x(), q2.y(), 0.0), edge.solid_side});
    }
  }
  std::vector<EdgeSample> samples(seeds.size());
  std::vector<char> usable(seeds.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(seeds.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const Seed& seed = seeds[i];
      const Eigen::Vector3d p = coarse * seed.q;
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.Project(p);
      const Eigen::Vector3d solid_q =
          seed.q + 0.001 * Eigen::Vector3d(seed.solid.x(), seed.solid.y(), 0);
      const Eigen::Vector2d g = (camera.Project(coarse * solid_q) - uv).normalized();
      const double d = camera.fb / p.z();
      const Eigen::Vector2d uv_right(uv.x() - d, uv.y());
      EdgeSample& sample = samples[i];
      sample.group = seed.group;
      sample.across_y = std::abs(g.y()) > std::abs(g.x());
      sample.left = Profile(left, rows, uv, g, o.half_length_px, o.step_px, n);
      sample.right = Profile(right, rows, uv_right, g, o.half_length_px, o.step_px, n);
      if (sample.left.empty() || sample.right.empty()) continue;
      // d(u, v)/d(x, y, z) of the left projection, and of the right one (u - f b / z).
      const double iz = 1.0 / p.z();
      const Eigen::Vector3d du(camera.f * iz, 0.0, -camera.f * p.x() * iz * iz);
      const Eigen::Vector3d dv(0.0, camera.fy * iz, -camera.fy * p.y() * iz * iz);
      const Eigen::Vector3d du_right = du + Eigen::Vector3d(0.0, 0.0, camera.fb * iz * iz);
      sample.left_per_m = g.x() * du + g.y() * dv;
      sample.right_per_m = g.x() * du_right + g.y() * dv;
      usable[i] = 1;
    }
  });
  std::vector<EdgeSample> kept;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (usable[i]) kept.push_back(std::move(samples[i]));
  }
  int groups = next_group;
  // The score of a shift over the samples of one direction: per group, the sum of both images'
  // steps (one polarity per group), its magnitude added up.
  std::vector<double> sums(groups);
  auto score = [&](const Eigen::Vector3d& shift, bool across_y) {
    std::fill(sums.begin(), sums.end(), 0.0);
    for (const EdgeSample& s : kept) {
      if (s.across_y != across_y) continue;
      sums[s.group] += At(s.left, s.left_per_m.dot(shift), o.step_px, n) +
                       At(s.right, s.right_per_m.dot(shift), o.step_px, n);
    }
    double total = 0.0;
    for (double v : sums) total += std::abs(v);
    return total;
  };
  int across[2] = {0, 0};
  for (const EdgeSample& s : kept) ++across[s.across_y ? 1 : 0];
  out.samples = static_cast<int>(kept.size());
  if (across[0] < 4 || across[1] < 4) return out;

  // A 1D search along one axis (metres per step, steps each way), then the parabola's vertex.
  const double lateral_step_m = o.step_px / px_per_m;
  const int lateral_steps = static_cast<int>(std::ceil(o.search_mm / 1000.0 / lateral_step_m));
  const double depth_step_m = o.depth_step_mm / 1000.0;
  const int depth_steps = static_cast<int>(std::ceil(o.search_mm / o.depth_step_mm));
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  auto search_y = [&]() {
    double best = -1.0, at_best = 0.0;
    std::vector<double> values(2 * lateral_steps + 1);
    for (int k = -lateral_steps; k <= lateral_steps; ++k) {
      values[k + lateral_steps] =
          score(Eigen::Vector3d(shift.x(), k * lateral_step_m, shift.z()), true);
      if (values[k + lateral_steps] > best) {
        best = values[k + lateral_steps];
        at_best = k;
      }
    }
    const int i = static_cast<int>(at_best) + lateral_steps;
    double offset = 0.0;
    if (i > 0 && i + 1 < static_cast<int>(values.size())) {
      offset = ParabolaPeakOffset(values[i - 1], values[i], values[i + 1]);
    }
    shift.y() = (at_best + offset) * lateral_step_m;
    return best;
  };
  // x and z together: the vertical edges' left positions fix x, their disparity z.
  auto search_xz = [&]() {
    double best = -1.0;
    int best_i = 0, best_k = 0;
    const int nx = 2 * lateral_steps + 1, nz = 2 * depth_steps + 1;
    cv::Mat values(nz, nx, CV_64F);
    for (int k = -depth_steps; k <= depth_steps; ++k) {
      for (int i = -lateral_steps; i <= lateral_steps; ++i) {
        const double v =
            score(Eigen::Vector3d(i * lateral_step_m, shift.y(), k * depth_step_m), false);
        values.at<double>(k + depth_steps, i + lateral_steps) = v;
        if (v > best) {
          best = v;
          best_i = i;
          best_k = k;
        }
      }
    }
    auto value = [&](int k, int i) {
      k = std::clamp(k + depth_steps, 0, nz - 1);
      i = std::clamp(i + lateral_steps, 0, nx - 1);
      return values.at<double>(k, i);
    };
    const double di =
        ParabolaPeakOffset(value(best_k, best_i - 1), best, value(best_k, best_i + 1));
    const double dk =
        ParabolaPeakOffset(value(best_k - 1, best_i), best, value(best_k + 1, best_i));
    shift.x() = (best_i + di) * lateral_step_m;
    shift.z() = (best_k + dk) * depth_step_m;
    return best;
  };
  out.score_before = score(shift, true) + score(shift, false);
  search_y();
  search_xz();
  search_y();
  out.score_after = score(shift, true) + score(shift, false);
  out.shift_m = shift;
  out.at_search_edge = std::abs(shift.x()) > 0.95 * o.search_mm / 1000.0 ||
                       std::abs(shift.y()) > 0.95 * o.search_mm / 1000.0 ||
                       std::abs(shift.z()) > 0.95 * o.search_mm / 1000.0;
  out.camera_from_pallet = coarse;
  out.camera_from_pallet.translation() += shift;
  out.ok = true;
  return out;
}

}  // namespace locate
}  // namespace pallet
