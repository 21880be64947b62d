// The rack beam's outline: lines across the window by their step in grey, the one with the
// beam's face below it and something else above, its edge's points and line.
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

namespace pallet::beam_internal {
namespace {

// The vertical step in grey at (u, v): two rows apart, three columns averaged, 8-bit scale.
double StepAt(const BeamFrame& f, int u, int v) {
  const float* above = f.left.ptr<float>(v - 1);
  const float* below = f.left.ptr<float>(v + 1);
  return (below[u - 1] + below[u] + below[u + 1] - above[u - 1] - above[u] - above[u + 1]) *
         (f.scale / 3.0);
}

}  // namespace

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
  // Per row (the line's height at the middle) and polarity, the best slope. Each column's steps
  // contiguous (the transpose), and per slope the rows' sums column by column, each in the order
  // of the columns.
  const cv::Mat column_steps = steps.t();
  std::vector<Candidate> best(static_cast<size_t>(2 * rows));
  std::vector<double> sums(static_cast<size_t>(rows));
  std::vector<int> counts(static_cast<size_t>(rows));
  for (int shift = -max_shift; shift <= max_shift; ++shift) {
    const double m = half_span > 0 ? shift / half_span : 0.0;
    std::fill(sums.begin(), sums.end(), 0.0);
    std::fill(counts.begin(), counts.end(), 0);
    for (int c = 0; c < columns; ++c) {
      const double u = u_begin + kColumnStep * c;
      const double dy = m * (u - u_mid);
      const float* column = column_steps.ptr<float>(c);
      for (int r = 0; r < rows; ++r) {
        const int y = static_cast<int>(std::lround(r + dy));
        if (y < 0 || y >= rows) continue;
        sums[r] += column[y];
        ++counts[r];
      }
    }
    for (int r = 0; r < rows; ++r) {
      const double sum = sums[r];
      const int n = counts[r];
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

// From the bottom up: a line inside the face has face above it, the face's lower edge none below
// it; the outline is the lowest with the face below and something else above (a line in the
// background above the beam may pass too, and is higher).
OutlineSearch FindOutline(const BeamOptions& o, const BeamFrame& f,
                          const std::vector<Candidate>& candidates,
                          const std::optional<Eigen::Vector3d>& seed, double expected_z,
                          const SearchWindow& window) {
  OutlineSearch search;
  const cv::Rect& roi = f.roi;
  const double band_px = o.face_band_mm / 1000.0 * f.cam.fy / expected_z;
  const int margin = static_cast<int>(std::ceil(window.max_disparity_px)) + 3;
  const size_t min_columns = static_cast<size_t>(std::ceil(o.min_edge_column_share * roi.width));
  const double u_mid = roi.x + roi.width / 2.0;
  for (size_t index = candidates.size(); index-- > 0;) {
    const Candidate& c = candidates[index];
    // The band starts below the beam's top, which shows between the outline and the face's top
    // edge where the camera looks down on it (the top's depth in the image at the expected
    // distance).
    const double top_px =
        std::max(0.0, (c.line.At(u_mid) - f.cam.cy) * o.beam_depth_mm / 1000.0 / expected_z);
    std::vector<cv::Point> band = BandPixels(f, c.line, 2.0 + top_px, band_px, margin);
    if (band.size() < 256) continue;
    const std::vector<cv::Point> strip_below =
        BandPixels(f, c.line, 2.0, 2.0 + o.outline_strip_px, margin);
    // With the depth stage's plane, a line whose rows below are not on it is not the outline:
    // skipped before the fit.
    if (seed && PlaneZncc(f, strip_below, *seed, 2) <
                    o.below_share * o.below_share * PlaneZncc(f, band, *seed, 4)) {
      continue;
    }
    const Eigen::Vector3d start_plane =
        seed ? *seed : SweepSeed(o, f, band, window.min_disparity_px, window.max_disparity_px);
    const PhotometricPlane fitted = AlignPlane(o, f, band, start_plane);
    search.best_seen = std::max(search.best_seen, fitted.zncc);
    const double d_mid = PlaneAt(fitted.abc, u_mid, c.line.At(u_mid));
    if (fitted.zncc < o.min_band_zncc || !(d_mid >= window.min_disparity_px - 1) ||
        !(d_mid <= window.max_disparity_px + 1)) {
      continue;
    }
    // A unique match: the agreement falls off with the plane moved.
    const Eigen::Vector3d shift(0.0, 0.0, o.peak_offset_px);
    const double off = std::max(PlaneZncc(f, band, fitted.abc + shift, 2),
                                PlaneZncc(f, band, fitted.abc - shift, 2));
    if (off > o.peak_share * fitted.zncc) continue;
    // The face reaches up to the outline, and what is above it is not on the face.
    const double below = MedianPlaneZncc(f, strip_below, fitted.abc, o.strip_segment_px);
    const double above =
        MedianPlaneZncc(f, BandPixels(f, c.line, -2.0 - o.outline_strip_px, -2.0, margin),
                        fitted.abc, o.strip_segment_px);
    if (below < o.below_share * fitted.zncc || above > o.above_share * below) continue;
    // The outline's own points must make a line across the window.
    const std::vector<Eigen::Vector2d> points = EdgePoints(o, f, c);
    Outline outline;
    if (points.size() < min_columns ||
        !FitLine(points, o.edge_outlier_px, &outline.line, &outline.points) ||
        outline.points.size() < min_columns) {
      search.most_edge_columns = std::max(search.most_edge_columns, outline.points.size());
      continue;
    }
    outline.index = index;
    outline.plane = fitted;
    outline.band = std::move(band);
    search.outline = std::move(outline);
    break;
  }
  return search;
}

// Whether something nearer than the face lies on most of the edge, from both images: the rows
// above the outline, in runs of strip_segment_px columns, through planes parallel to the face
// from the face to hidden_max_nearer_mm nearer; their agreement at each plane the median over the
// runs. Hidden where that median's best, hidden_min_nearer_mm nearer or more, reaches
// hidden_min_zncc and the face plane's own is at most peak_share of it. A board grained along its
// length (a pallet's bottom board on the beam) gives the depth stage nothing there, and its lower
// edge passed for the beam's, 8 mm low. The median over the runs: one run's best plane is often
// chance (0.2-0.5 over 256 pixels and some 30 planes), the median of 30 runs' much less so.
bool NearerAbove(const BeamOptions& o, const BeamFrame& f, const Outline& outline) {
  const double u_mid = f.roi.x + (f.roi.width - 1) / 2.0;
  const double d0 = PlaneAt(outline.plane.abc, u_mid, outline.line.At(u_mid));
  if (!(d0 > 0)) return false;
  const double z0 = f.cam.fb / d0;
  const double z_near = z0 - o.hidden_max_nearer_mm / 1000.0;
  const double shift_min = f.cam.fb / (z0 - o.hidden_min_nearer_mm / 1000.0) - d0;
  const double shift_max = z_near > 0.1 ? f.cam.fb / z_near - d0 : shift_min;
  if (!(shift_max > shift_min)) return false;
  constexpr double kStepPx = 0.5;
  double d_max = 0;
  for (int u : {f.roi.x, f.roi.x + f.roi.width - 1}) {
    d_max = std::max(d_max, PlaneAt(outline.plane.abc, u, outline.line.At(u)));
  }
  const int margin = static_cast<int>(std::ceil(d_max + shift_max)) + 3;
  const std::vector<cv::Point> strip =
      BandPixels(f, outline.line, -2.0 - o.outline_strip_px, -2.0, margin);
  const int steps = static_cast<int>(std::floor(shift_max / kStepPx));
  std::vector<double> agreement(static_cast<size_t>(steps + 1));
  for (int k = 0; k <= steps; ++k) {
    agreement[static_cast<size_t>(k)] = MedianPlaneZncc(
        f, strip, outline.plane.abc + Eigen::Vector3d(0, 0, k * kStepPx), o.strip_segment_px);
  }
  int best = -1;
  for (int k = static_cast<int>(std::ceil(shift_min / kStepPx)); k <= steps; ++k) {
    if (best < 0 || agreement[static_cast<size_t>(k)] > agreement[static_cast<size_t>(best)]) {
      best = k;
    }
  }
  if (best < 0) return false;
  const double peak = agreement[static_cast<size_t>(best)];
  return peak >= o.hidden_min_zncc && agreement[0] <= o.peak_share * peak;
}

// The edge's columns where something nearer than the face lies just above it: measured by the
// depth stage, or seen by both images (NearerAbove).
int HiddenColumns(const BeamOptions& o, const BeamFrame& f, const Outline& outline) {
  if (NearerAbove(o, f, outline)) return static_cast<int>(outline.points.size());
  int hidden = 0;
  for (const Eigen::Vector2d& p : outline.points) {
    const int x = static_cast<int>(p.x()) - f.roi.x;
    for (int dy = 3; dy <= 8; ++dy) {
      const int y = static_cast<int>(std::floor(p.y())) - dy - f.roi.y;
      if (y < 0 || y >= f.roi.height || !f.valid.at<uint8_t>(y, x)) continue;
      hidden +=
          f.disparity.at<float>(y, x) > PlaneAt(outline.plane.abc, f.roi.x + x, f.roi.y + y) + 2.0;
      break;
    }
  }
  return hidden;
}

// The share of the band that the depth stage measured on the plane (for the record).
double MeasuredShare(const BeamOptions& o, const BeamFrame& f, const Outline& outline) {
  int on_plane = 0;
  for (const cv::Point& q : outline.band) {
    const int x = q.x - f.roi.x, y = q.y - f.roi.y;
    if (x < 0 || y < 0 || x >= f.roi.width || y >= f.roi.height || !f.valid.at<uint8_t>(y, x)) {
      continue;
    }
    on_plane += std::abs(f.disparity.at<float>(y, x) - PlaneAt(outline.plane.abc, q.x, q.y)) <=
                o.plane_inlier_px;
  }
  return outline.band.empty() ? 0.0 : static_cast<double>(on_plane) / outline.band.size();
}

// A line above the outline by the top's height in the image, with its own points on a line: the
// top's rear edge, and the outline its front edge.
bool FrontEdgeSeen(const BeamOptions& o, const BeamFrame& f,
                   const std::vector<Candidate>& candidates, const Outline& outline,
                   size_t min_columns) {
  const double u_mid = f.roi.x + (f.roi.width - 1) / 2.0;
  const double z = f.cam.fb / PlaneAt(outline.plane.abc, u_mid, outline.line.At(u_mid));
  const double y = (outline.line.At(u_mid) - f.cam.cy) * z / f.cam.fy;
  const double depth = o.beam_depth_mm / 1000.0;
  const double top_px = f.cam.fy * y * depth / (z * (z + depth));
  for (size_t index = 0; index < outline.index; ++index) {
    const double gap = outline.line.At(u_mid) - candidates[index].line.At(u_mid);
    if (std::abs(gap - top_px) > o.top_gap_tolerance_px) continue;
    const std::vector<Eigen::Vector2d> points = EdgePoints(o, f, candidates[index]);
    std::vector<Eigen::Vector2d> on_line;
    Line line;
    if (points.size() >= min_columns && FitLine(points, o.edge_outlier_px, &line, &on_line) &&
        on_line.size() >= min_columns) {
      return true;
    }
  }
  return false;
}

std::optional<double> FaceStartPx(const BeamOptions& o, const BeamFrame& f, const Outline& outline,
                                  int margin_px) {
  constexpr int kFirst = -4, kLast = 8, kPlateauFirst = 4;
  std::array<double, kLast - kFirst + 1> agreement{};
  for (int k = kFirst; k <= kLast; ++k) {
    agreement[static_cast<size_t>(k - kFirst)] =
        PlaneZncc(f, BandPixels(f, outline.line, k - 0.5, k + 0.49, margin_px), outline.plane.abc);
  }
  std::array<double, kLast - kPlateauFirst + 1> plateau{};
  std::copy(agreement.end() - plateau.size(), agreement.end(), plateau.begin());
  std::nth_element(plateau.begin(), plateau.begin() + plateau.size() / 2, plateau.end());
  const double half = 0.5 * plateau[plateau.size() / 2];
  if (!(half >= 0.5 * o.min_band_zncc)) return std::nullopt;
  if (agreement[0] >= half) return static_cast<double>(kFirst);
  for (size_t i = 1; i < agreement.size(); ++i) {
    if (agreement[i] >= half) {
      const double row = static_cast<double>(kFirst) + static_cast<double>(i) - 1.0;
      return row + (half - agreement[i - 1]) / (agreement[i] - agreement[i - 1]);
    }
  }
  return std::nullopt;
}

}  // namespace pallet::beam_internal
