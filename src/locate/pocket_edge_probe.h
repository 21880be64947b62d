#pragma once

// The window check's probe of the pockets' edges (internal, window_check.cc's): where a face
// placed in the envelope would have its pockets' top, bottom and inner side edges, whether the
// left image shows them (WindowCheckOptions::use_pocket_edges).
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "locate_internal.h"
#include "pallet/locate/window_check.h"

namespace pallet::locate {

// The pockets' edges of a face placed at the expected centre plus (dx, dy) metres on the face
// plane, looked for in the left image (see WindowCheckOptions::use_pocket_edges).
class PocketEdgeProbe {
 public:
  // `mean_grey`: the left window's mean on the 8-bit scale.
  PocketEdgeProbe(const WindowCheckOptions& o, const cv::Mat& left, cv::Range rows, double scale,
                  double mean_grey, const PalletFace& face, const Eigen::Vector2d& focal_px,
                  const Eigen::Vector2d& centre_px, const Eigen::Vector3d& expected)
      : o_(o),
        left_(left),
        rows_(rows),
        scale_(scale),
        face_(face),
        f_(focal_px),
        c_(centre_px),
        e_(expected) {
    const double rounding_px = 0.5 * o.placement_step_mm / 1000.0 * f_.maxCoeff() / e_.z();
    slack_px_ = static_cast<int>(std::ceil(rounding_px)) + o.pocket_edge_slack_px;
    // A dim window's edges are as faint as its grey levels.
    min_step_grey_ =
        std::min(o.min_pocket_edge_step_grey, o.min_pocket_edge_step_share_of_mean * mean_grey);
  }

  // How many of the pockets' six edges (top, bottom and the side towards the face's centre: a
  // pocket's outer side edge is where a neighbour's silhouette or an upright often stands) the
  // image shows; -1 when one of them leaves the rows read.
  int Seen(double dx, double dy) const {
    int seen = 0;
    // The face's extent along each edge: the continuations stay on the face.
    const double fu0 = U(face_.bounds.x_min + dx), fu1 = U(face_.bounds.x_max + dx);
    const double fv0 = V(face_.bounds.y_min + dy), fv1 = V(face_.bounds.y_max + dy);
    const double centre_u = U(face_.bounds.Center().x() + dx);
    for (const FaceRect& p : face_.pockets) {
      const double u0 = U(p.x_min + dx), u1 = U(p.x_max + dx);
      const double v0 = V(p.y_min + dy), v1 = V(p.y_max + dy);
      const double du = 0.5 * (1.0 - o_.pocket_edge_span_share) * (u1 - u0);
      const double dv = 0.5 * (1.0 - o_.pocket_edge_span_share) * (v1 - v0);
      const double inner_u = std::abs(u0 - centre_u) < std::abs(u1 - centre_u) ? u0 : u1;
      const double steps[3] = {Step(true, v0, u0, u1, du, fu0, fu1),
                               Step(true, v1, u0, u1, du, fu0, fu1),
                               Step(false, inner_u, v0, v1, dv, fv0, fv1)};
      for (double s : steps) {
        if (s < 0) return -1;
        seen += s >= min_step_grey_ ? 1 : 0;
      }
    }
    return seen;
  }

 private:
  double U(double x) const { return c_.x() + f_.x() * (x + e_.x()) / e_.z(); }
  double V(double y) const { return c_.y() + f_.y() * (y + e_.y()) / e_.z(); }

  // The step (8-bit grey) of a pocket's edge at `at` (a row when `horizontal`, else a column)
  // between the pocket's corners `from` and `to`: of the mean across the edge over the span less
  // `margin` at both ends, cut in kChunks pieces, the weakest piece's largest step over the
  // slack, less the largest step at any offset on the edge's continuations beyond the corners
  // (on the face, within [face_from, face_to]), where a pocket's edge ends but a beam's runs on
  // and where the surface's own texture shows what its steps are; at least 0, and -1 when the
  // edge leaves the rows read.
  double Step(bool horizontal, double at, double from, double to, double margin, double face_from,
              double face_to) const {
    const int centre = static_cast<int>(std::lround(at));
    const int a = static_cast<int>(std::ceil(from + margin));
    const int b = static_cast<int>(std::floor(to - margin));
    const int lo = centre - slack_px_ - kSide, hi = centre + slack_px_ + kSide;
    const int along_start = horizontal ? 0 : rows_.start;
    const int along_end = (horizontal ? left_.cols : rows_.end) - 1;
    if (b - a < 4 * kChunks) return -1;
    if (horizontal ? (lo < rows_.start || hi >= rows_.end) : (lo < 0 || hi >= left_.cols)) {
      return -1;
    }
    if (a < along_start || b > along_end) return -1;
    const int length = std::max(3, static_cast<int>(kContinuation * (b - a)));
    const int l1 = static_cast<int>(std::floor(from)) - kCornerGapPx;
    const int l0 = std::max({along_start, l1 - length, static_cast<int>(std::ceil(face_from)) + 2});
    const int r0 = static_cast<int>(std::ceil(to)) + kCornerGapPx;
    const int r1 = std::min({along_end, r0 + length, static_cast<int>(std::floor(face_to)) - 2});
    const std::vector<double> before = Profile(horizontal, lo, hi, l0, l1);
    const std::vector<double> after = Profile(horizontal, lo, hi, r0, r1);
    double outside = 0.0;
    for (int k = kSide; k + kSide <= hi - lo + 1; ++k) {  // the edge between k - 1 and k
      outside = std::max({outside, std::abs(StepAt(before, k)), std::abs(StepAt(after, k))});
    }
    // Each piece must show the edge: a neighbour's or an upright's edge that reaches into the
    // span's end is no pocket edge.
    double weakest = std::numeric_limits<double>::infinity();
    for (int c = 0; c < kChunks; ++c) {
      const int c0 = a + (b - a + 1) * c / kChunks, c1 = a + (b - a + 1) * (c + 1) / kChunks - 1;
      const std::vector<double> inside = Profile(horizontal, lo, hi, c0, c1);
      double best = 0.0;
      for (int k = kSide; k + kSide <= hi - lo + 1; ++k)
        best = std::max(best, std::abs(StepAt(inside, k)));
      weakest = std::min(weakest, best);
    }
    return std::max(0.0, weakest - outside) * scale_;
  }

  // The mean over [a0, a1] along the edge, for each row (or column) lo..hi across it; zeros
  // for an empty range.
  std::vector<double> Profile(bool horizontal, int lo, int hi, int a0, int a1) const {
    std::vector<double> profile(hi - lo + 1, 0.0);
    if (a1 < a0) return profile;
    for (int k = lo; k <= hi; ++k) {
      double sum = 0.0;
      for (int t = a0; t <= a1; ++t)
        sum += horizontal ? left_.at<float>(k, t) : left_.at<float>(t, k);
      profile[k - lo] = sum / (a1 - a0 + 1);
    }
    return profile;
  }

  static double StepAt(const std::vector<double>& profile, int k) {
    double before = 0.0, after = 0.0;
    for (int j = 1; j <= kSide; ++j) {
      before += profile[k - j];
      after += profile[k + j - 1];
    }
    return (after - before) / kSide;
  }

  static constexpr int kSide = 3;    // rows (or columns) averaged on either side of the edge
  static constexpr int kChunks = 4;  // pieces of an edge's span, each looked at alone
  // The continuation's length on each side, a share of the span inside the pocket.
  static constexpr double kContinuation = 0.3;
  // Pixels left out beyond a corner, where the lens blur still carries the pocket's edge.
  static constexpr int kCornerGapPx = 3;

  const WindowCheckOptions& o_;
  const cv::Mat& left_;
  cv::Range rows_;
  double scale_;
  const PalletFace& face_;
  Eigen::Vector2d f_, c_;
  Eigen::Vector3d e_;
  int slack_px_ = 0;
  double min_step_grey_ = 0.0;
};

}  // namespace pallet::locate
