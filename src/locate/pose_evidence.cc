// The refinement's evidence: the face cells (depth-stage pixels averaged inside the solid parts)
// and the sub-pixel edge points across the model's solid/void boundaries, around a pose.
#include "pose_evidence.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"

namespace pallet::locate {

EvidenceCount CountEvidence(const std::vector<EdgePoint>& edges) {
  EvidenceCount c;
  for (const EdgePoint& e : edges) {
    if (e.right) {
      ++c.right;
    } else {
      (std::abs(e.g.x()) > std::abs(e.g.y()) ? c.across_x : c.across_y)++;
    }
  }
  return c;
}

PoseEvidence::PoseEvidence(const PoseRefinementOptions& o, const PalletFace& face,
                           const Camera& camera, const cv::Mat& left, const OrganizedCloud& cloud,
                           double on_plane_mm, const PhotoEvidence* photo)
    : o_(o),
      face_(face),
      camera_(camera),
      left_(left),
      cloud_(cloud),
      on_plane_m_(on_plane_mm / 1000.0),
      photo_(photo),
      photo_offset_px_(photo != nullptr ? photo->window_px / 2 + 2.0 : 0.0) {
  double max_grey = 0.0;
  cv::minMaxLoc(left_(cloud_.roi_px), nullptr, &max_grey);
  scale_ = EightBitScale(max_grey);
}

// The side of a face cell in pixels at the distance of `pose`.
int PoseEvidence::CellPx(const Pose& pose) const {
  const double m_per_px = pose.translation().z() / camera_.f;
  return std::max(2, static_cast<int>(std::lround(o_.plane_cell_mm / 1000.0 / m_per_px)));
}

// Face pixels, averaged in cells: inside the solid parts (inset by a few pixels' footprint)
// and on the plane of `pose`.
std::vector<PlaneCell> PoseEvidence::PlaneCells(const Pose& pose) const {
  const cv::Rect roi = cloud_.roi_px;
  const double z = pose.translation().z();
  const double m_per_px = z / camera_.f;
  cv::Mat mask = cv::Mat::zeros(roi.size(), CV_8U);
  // (The mask holds each rectangle's index + 1.)
  for (size_t index = 0; index < face_.solid_rects.size() && index < 255; ++index) {
    const FaceRect r =
        face_.solid_rects[index].Inset(o_.cell_inset_px * m_per_px + o_.cell_inset_mm / 1000.0);
    if (r.Width() <= 0 || r.Height() <= 0) continue;
    std::vector<cv::Point> polygon;
    for (const auto& corner :
         {Eigen::Vector2d(r.x_min, r.y_min), Eigen::Vector2d(r.x_max, r.y_min),
          Eigen::Vector2d(r.x_max, r.y_max), Eigen::Vector2d(r.x_min, r.y_max)}) {
      const Eigen::Vector2d uv = camera_.Project(pose * Eigen::Vector3d(corner.x(), corner.y(), 0));
      polygon.emplace_back(static_cast<int>(std::lround(uv.x())) - roi.x,
                           static_cast<int>(std::lround(uv.y())) - roi.y);
    }
    cv::fillConvexPoly(mask, polygon, cv::Scalar(static_cast<double>(index + 1)));
  }
  const double tol_px = camera_.fb * on_plane_m_ / (z * z);
  const PlaneDisparityModel plane(camera_, pose);
  const int k = CellPx(pose);
  // The rows of cells side by side; their cells are joined in the rows' order.
  const int cell_rows = roi.height / k, cell_cols = roi.width / k;
  std::vector<std::vector<PlaneCell>> per_row(cell_rows);
  cv::parallel_for_(cv::Range(0, cell_rows), [&](const cv::Range& range) {
    for (int row = range.start; row < range.end; ++row) {
      const int y0 = row * k;
      for (int column = 0; column < cell_cols; ++column) {
        const int x0 = column * k;
        double su = 0, sv = 0, sd = 0;
        int n = 0, part = 0;
        for (int y = y0; y < y0 + k; ++y) {
          const uint8_t* m = mask.ptr<uint8_t>(y);
          const float* d = cloud_.disparity_px.ptr<float>(y);
          const uint8_t* valid = cloud_.valid.ptr<uint8_t>(y);
          for (int x = x0; x < x0 + k; ++x) {
            if (!m[x] || !valid[x]) continue;
            const double u = roi.x + x, v = roi.y + y;
            if (std::abs(d[x] - plane(u, v)) > tol_px) continue;
            su += u;
            sv += v;
            sd += d[x];
            ++n;
            part = m[x] - 1;
          }
        }
        if (n * 2 < k * k) continue;
        per_row[row].push_back({su / n, sv / n, sd / n, part});
      }
    }
  });
  std::vector<PlaneCell> cells;
  for (const std::vector<PlaneCell>& row : per_row)
    cells.insert(cells.end(), row.begin(), row.end());
  return cells;
}

// Disparity at a pixel of the window (NaN outside it or where invalid).
float PoseEvidence::DisparityAt(const Eigen::Vector2d& uv) const {
  const int x = static_cast<int>(std::lround(uv.x())) - cloud_.roi_px.x;
  const int y = static_cast<int>(std::lround(uv.y())) - cloud_.roi_px.y;
  if (x < 0 || y < 0 || x >= cloud_.roi_px.width || y >= cloud_.roi_px.height) return NAN;
  return cloud_.disparity_px.at<float>(y, x);
}

// The strongest step of `image` across an edge at `u0` (normal g, searched n_steps of `step`
// pixels each way) on a profile averaged along it: its sub-pixel position and its signed
// strength (grey levels over one pixel, 8-bit scale). With `sign` (+1 or -1) only steps of
// that sign count. False when the strongest lies at the search's end or is below min_step.
bool PoseEvidence::FindStep(const cv::Mat& image, const Eigen::Vector2d& u0,
                            const Eigen::Vector2d& g, int n_steps, double step, int sign,
                            double min_step, Eigen::Vector2d* e, double* strength) const {
  const Eigen::Vector2d tangent(-g.y(), g.x());
  const int half = std::max(1, static_cast<int>(std::lround(0.5 / step)));
  const int m = n_steps;
  std::vector<double> profile(2 * m + 1, 0.0);
  for (int i = -m; i <= m; ++i) {
    double sum = 0.0;
    for (int t = -o_.edge_half_length_px; t <= o_.edge_half_length_px; ++t) {
      const Eigen::Vector2d at = u0 + (i * step) * g + t * tangent;
      sum += BilinearAt(image, at.x(), at.y());
    }
    profile[i + m] = sum * scale_ / (2 * o_.edge_half_length_px + 1);
  }
  // Its derivative over one pixel, within the search range.
  std::vector<double> derivative(profile.size(), 0.0);
  int best = -1;
  auto value = [&](int i) { return sign == 0 ? std::abs(derivative[i]) : sign * derivative[i]; };
  for (int i = half; i <= 2 * m - half; ++i) {
    derivative[i] = profile[i + half] - profile[i - half];
    if (best < 0 || value(i) > value(best)) best = i;
  }
  if (best <= half || best >= 2 * m - half) return false;
  if (value(best) < min_step) return false;
  const double offset = ParabolaPeakOffset(value(best - 1), value(best), value(best + 1));
  *e = u0 + ((best - m + offset) * step) * g;
  *strength = derivative[best];
  return true;
}

// Sub-pixel edge points along every model edge, searched across the projection of `pose`.
std::vector<EdgePoint> PoseEvidence::EdgePoints(const Pose& pose, double search_px,
                                                int* candidates) const {
  std::vector<EdgePoint> points;
  *candidates = 0;
  const double z = pose.translation().z();
  const double m_per_px = z / camera_.f;
  const double step = 0.5;
  const int n_steps = static_cast<int>(std::ceil((search_px + 1.0) / step));
  const cv::Rect inner(cloud_.roi_px.x + 2, cloud_.roi_px.y + 2, cloud_.roi_px.width - 4,
                       cloud_.roi_px.height - 4);
  const double tol_px = camera_.fb * on_plane_m_ / (z * z);
  const PlaneDisparityModel plane(camera_, pose);
  const double reach = search_px + o_.edge_half_length_px + 3.0;
  // The step an edge needs; with the images' noise (photo_), down to min_edge_step_sigmas of
  // the profile derivative's noise (the difference of two averages along the edge).
  double min_step = o_.min_edge_step_grey;
  if (photo_ != nullptr) {
    const float mean_grey = static_cast<float>(cv::mean(left_(cloud_.roi_px))[0] * scale_);
    const double profile_sigma =
        std::sqrt(2.0 * photo_->noise.At(mean_grey) / (2 * o_.edge_half_length_px + 1));
    min_step = std::min(min_step, o_.min_edge_step_sigmas * profile_sigma);
  }
  // The edges side by side; their points are joined in the edges' order.
  const int n_edges = static_cast<int>(face_.edges.size());
  std::vector<std::vector<EdgePoint>> per_edge(n_edges);
  std::vector<int> per_edge_candidates(n_edges, 0);
  cv::parallel_for_(cv::Range(0, n_edges), [&](const cv::Range& range) {
    for (int edge_index = range.start; edge_index < range.end; ++edge_index) {
      const FaceEdge& edge = face_.edges[edge_index];
      const double length = (edge.b - edge.a).norm();
      const double corner = o_.edge_corner_px * m_per_px;
      const int n =
          static_cast<int>(std::floor((length - 2 * corner) / (o_.edge_spacing_mm / 1000.0)));
      if (n < 1) continue;
      std::vector<EdgePoint> found;
      std::vector<int> signs;
      for (int s = 0; s < n; ++s) {
        const double alpha = (corner + (s + 0.5) * (length - 2 * corner) / n) / length;
        const Eigen::Vector2d q2 = edge.a + alpha * (edge.b - edge.a);
        const Eigen::Vector3d q(q2.x(), q2.y(), 0.0);
        const Eigen::Vector3d p = pose * q;
        if (p.z() <= 0) continue;
        const Eigen::Vector2d u0 = camera_.Project(p);
        const Eigen::Vector3d q_solid(q2.x() + 0.001 * edge.solid_side.x(),
                                      q2.y() + 0.001 * edge.solid_side.y(), 0.0);
        const Eigen::Vector2d g = (camera_.Project(pose * q_solid) - u0).normalized();
        const Eigen::Vector2d tangent(-g.y(), g.x());
        if (!inner.contains(
                cv::Point(static_cast<int>(u0.x() - reach), static_cast<int>(u0.y() - reach))) ||
            !inner.contains(
                cv::Point(static_cast<int>(u0.x() + reach), static_cast<int>(u0.y() + reach)))) {
          continue;
        }
        ++per_edge_candidates[edge_index];
        double strength = 0.0;
        Eigen::Vector2d e;
        if (!FindStep(left_, u0, g, n_steps, step, 0, min_step, &e, &strength)) continue;
        // The disparity agrees: the face plane on the solid side, not on the other.
        const Eigen::Vector2d solid_px = e + 3.0 * g, void_px = e - 3.0 * g;
        const float d_solid = DisparityAt(solid_px), d_void = DisparityAt(void_px);
        // Where the depth stage has no disparity, the images through the plane (photo_): the
        // solid side must not disagree with the plane, the void side must not agree (a grain
        // line inside a board has the board on both sides). Their windows keep clear of the
        // edge.
        auto judge = [&](const Eigen::Vector2d& at) {
          return JudgePhoto(*photo_, static_cast<int>(std::lround(at.x())),
                            static_cast<int>(std::lround(at.y())), plane(at.x(), at.y()));
        };
        if (!std::isfinite(d_solid)) {
          if (photo_ == nullptr || judge(e + photo_offset_px_ * g) == PhotoVerdict::kDisagrees) {
            continue;
          }
        } else if (std::abs(d_solid - plane(solid_px.x(), solid_px.y())) > tol_px) {
          continue;
        }
        if (std::isfinite(d_void)) {
          if (std::abs(d_void - plane(void_px.x(), void_px.y())) <= tol_px) continue;
        } else if (photo_ != nullptr && judge(e - photo_offset_px_ * g) == PhotoVerdict::kAgrees) {
          continue;
        }
        const int sign = strength > 0 ? 1 : -1;
        found.push_back({q, e, g});
        signs.push_back(sign);
        // A vertical edge, with the images through the plane: the same step in the right image
        // at the plane's disparity (within the disparity's tolerance), for the depth.
        if (photo_ != nullptr && std::abs(g.x()) > std::abs(g.y())) {
          const Eigen::Vector2d at_right(e.x() - plane(e.x(), e.y()), e.y());
          const int right_steps = static_cast<int>(std::ceil((tol_px + 1.0) / step));
          const double right_reach = right_steps * step + o_.edge_half_length_px + 3.0;
          if (at_right.x() - right_reach < 0 ||
              at_right.x() + right_reach >= photo_->right.cols - 1) {
            continue;
          }
          Eigen::Vector2d e_right;
          double right_strength = 0.0;
          if (FindStep(photo_->right, at_right, g, right_steps, step, sign, min_step, &e_right,
                       &right_strength)) {
            found.push_back({q, e_right, g, true});
            signs.push_back(sign);
          }
        }
      }
      // Along one edge the step has one sign (the wood brighter or darker than the void).
      int sum = 0;
      for (size_t i = 0; i < found.size(); ++i) sum += found[i].right ? 0 : signs[i];
      const int majority = sum >= 0 ? 1 : -1;
      for (size_t i = 0; i < found.size(); ++i) {
        if (signs[i] == majority) {
          per_edge[edge_index].push_back(found[i]);
          per_edge[edge_index].back().edge = edge_index;
        }
      }
    }
  });
  for (int i = 0; i < n_edges; ++i) {
    points.insert(points.end(), per_edge[i].begin(), per_edge[i].end());
    *candidates += per_edge_candidates[i];
  }
  return points;
}

}  // namespace pallet::locate
