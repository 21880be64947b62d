// The Ceres refinement of camera_from_pallet from the coarse pose: the face's disparities
// (averaged in cells) against the disparity the face plane predicts, and sub-pixel intensity
// edges along the model's solid/void boundaries against their projection, each with a robust
// loss; then its covariance.
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <numeric>
#include <vector>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"
#include "locate_internal.h"

namespace pallet::locate {
namespace {

// camera_from_pallet = (R0 * Exp(w), t): w a small rotation in the pallet frame.
template <typename T>
void PalletToCamera(const Eigen::Matrix3d& r0, const T* w, const T* t, const double* q, T* p) {
  const T qt[3] = {T(q[0]), T(q[1]), T(q[2])};
  T rotated[3];
  ceres::AngleAxisRotatePoint(w, qt, rotated);
  for (int i = 0; i < 3; ++i) {
    p[i] = T(r0(i, 0)) * rotated[0] + T(r0(i, 1)) * rotated[1] + T(r0(i, 2)) * rotated[2] + t[i];
  }
}

// A cell of face pixels: its mean disparity against the face plane's disparity at its mean pixel
// (a plane's disparity is affine in the pixel, so the mean of one is the other at the mean).
struct PlaneCellCost {
  Eigen::Matrix3d r0;
  double ray[3];  // normalised ray of the cell's mean pixel
  double disparity_px;
  double fb;
  double inv_sigma;

  template <typename T>
  bool operator()(const T* w, const T* t, T* residual) const {
    // The pallet's origin maps to t, its z axis's end to t + normal.
    const double z_axis[3] = {0.0, 0.0, 1.0};
    T axis_end[3];
    PalletToCamera(r0, w, t, z_axis, axis_end);
    T normal_dot_ray = T(0.0), distance = T(0.0);
    for (int i = 0; i < 3; ++i) {
      const T n = axis_end[i] - t[i];
      normal_dot_ray += n * T(ray[i]);
      distance += n * t[i];
    }
    residual[0] = (T(fb) * normal_dot_ray / distance - T(disparity_px)) * T(inv_sigma);
    return true;
  }
};

// A point on a model edge (pallet frame) against the image edge found across it: the distance
// along the image normal g between its projection and the edge point e. In the right image
// (fb = f * baseline), the projection is shifted by the disparity f b / z.
struct EdgeCost {
  Eigen::Matrix3d r0;
  double q[3];
  double e[2];
  double g[2];
  double f, fy, cx, cy;
  double fb;
  double inv_sigma;

  template <typename T>
  bool operator()(const T* w, const T* t, T* residual) const {
    T p[3];
    PalletToCamera(r0, w, t, q, p);
    const T u = T(cx) + T(f) * p[0] / p[2] - T(fb) / p[2];
    const T v = T(cy) + T(fy) * p[1] / p[2];
    residual[0] = (T(g[0]) * (u - T(e[0])) + T(g[1]) * (v - T(e[1]))) * T(inv_sigma);
    return true;
  }
};

struct PlaneCell {
  double u, v, d;
  int part = 0;  // the index of the face's solid rectangle it lies on
};

struct EdgePoint {
  Eigen::Vector3d q;
  Eigen::Vector2d e, g;
  bool right = false;  // found in the right image
  int edge = 0;        // the model edge's index
};

// The disparity the face plane of `pose` predicts, affine in the pixel: a u + b v + c.
struct PlaneDisparityModel {
  double a = 0, b = 0, c = 0;
  PlaneDisparityModel(const Camera& camera, const Pose& pose) {
    const Eigen::Vector3d n = pose.linear().col(2);
    const double k = camera.fb / n.dot(pose.translation());
    a = k * n.x() / camera.f;
    b = k * n.y() / camera.fy;
    c = k * (n.z() - n.x() * camera.cx / camera.f - n.y() * camera.cy / camera.fy);
  }
  double operator()(double u, double v) const { return a * u + b * v + c; }
};

class Refiner {
 public:
  Refiner(const PoseRefinementOptions& o, const PalletFace& face, const Camera& camera,
          const cv::Mat& left, const OrganizedCloud& cloud, double on_plane_mm,
          const PhotoEvidence* photo)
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
  int CellPx(const Pose& pose) const {
    const double m_per_px = pose.translation().z() / camera_.f;
    return std::max(2, static_cast<int>(std::lround(o_.plane_cell_mm / 1000.0 / m_per_px)));
  }

  // Face pixels, averaged in cells: inside the solid parts (inset by a few pixels' footprint)
  // and on the plane of `pose`.
  std::vector<PlaneCell> PlaneCells(const Pose& pose) const {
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
        const Eigen::Vector2d uv =
            camera_.Project(pose * Eigen::Vector3d(corner.x(), corner.y(), 0));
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
  float DisparityAt(const Eigen::Vector2d& uv) const {
    const int x = static_cast<int>(std::lround(uv.x())) - cloud_.roi_px.x;
    const int y = static_cast<int>(std::lround(uv.y())) - cloud_.roi_px.y;
    if (x < 0 || y < 0 || x >= cloud_.roi_px.width || y >= cloud_.roi_px.height) return NAN;
    return cloud_.disparity_px.at<float>(y, x);
  }

  // The strongest step of `image` across an edge at `u0` (normal g, searched n_steps of `step`
  // pixels each way) on a profile averaged along it: its sub-pixel position and its signed
  // strength (grey levels over one pixel, 8-bit scale). With `sign` (+1 or -1) only steps of
  // that sign count. False when the strongest lies at the search's end or is below min_step.
  bool FindStep(const cv::Mat& image, const Eigen::Vector2d& u0, const Eigen::Vector2d& g,
                int n_steps, double step, int sign, double min_step, Eigen::Vector2d* e,
                double* strength) const {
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
  std::vector<EdgePoint> EdgePoints(const Pose& pose, double search_px, int* candidates) const {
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
          } else if (photo_ != nullptr &&
                     judge(e - photo_offset_px_ * g) == PhotoVerdict::kAgrees) {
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

  const PoseRefinementOptions& o_;
  const PalletFace& face_;
  const Camera& camera_;
  const cv::Mat& left_;
  const OrganizedCloud& cloud_;
  double on_plane_m_;
  const PhotoEvidence* photo_;
  double photo_offset_px_;
  double scale_ = 1.0;
};

// An edge point's group: its model edge, in the left or the right image.
int GroupOf(const EdgePoint& e) { return 2 * e.edge + (e.right ? 1 : 0); }

// Edge points of the left image that fix x (vertical edges) and y; the right image's fix the
// depth as the face cells do.
struct EvidenceCount {
  int across_x = 0, across_y = 0, right = 0;
};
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

// The residuals of `ids` without their loss, in pixels (each block's residual is scaled by
// 1 / sigma).
std::vector<double> ResidualsPx(ceres::Problem& problem,
                                const std::vector<ceres::ResidualBlockId>& ids, double sigma) {
  ceres::Problem::EvaluateOptions eval;
  eval.residual_blocks = ids;
  eval.apply_loss_function = false;
  std::vector<double> residuals;
  problem.Evaluate(eval, nullptr, &residuals, nullptr, nullptr);
  for (double& r : residuals) r *= sigma;
  return residuals;
}

double RobustSigma(std::vector<double> values) {
  if (values.empty()) return 0.0;
  for (double& v : values) v = std::abs(v);
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return 1.4826 * values[values.size() / 2];
}

}  // namespace

Refinement RefinePose(const PoseRefinementOptions& o, const PalletFace& face, const Camera& camera,
                      const cv::Mat& left, const OrganizedCloud& cloud, double on_plane_mm,
                      int tile_px, const Pose& coarse, const PhotoEvidence* photo) {
  Refinement out;
  out.camera_from_pallet = coarse;
  const Refiner refiner(o, face, camera, left, cloud, on_plane_mm, photo);
  // The face cells per tile of the depth stage, at the coarse pose's distance.
  const double cell_px = refiner.CellPx(coarse);
  out.correlation_inflation =
      std::max(o.min_correlation_inflation, std::pow(tile_px / cell_px, 2.0));
  const double inflation = out.correlation_inflation;
  double plane_sigma = o.plane_sigma_px, edge_sigma = o.edge_sigma_px;
  Pose pose = coarse;
  for (int round = 0; round < std::max(1, o.rounds); ++round) {
    const std::vector<PlaneCell> cells = refiner.PlaneCells(pose);
    int candidates = 0;
    // The first round searches from the coarse pose, the later ones near the refined edges.
    const double search_px =
        round == 0 ? o.edge_search_px : std::min(o.edge_search_px, o.later_round_edge_search_px);
    std::vector<EdgePoint> edges = refiner.EdgePoints(pose, search_px, &candidates);
    // Whether the face cells and these edge points fix the pose: the depth (cells, or the right
    // image's points) and x and y (points on vertical and on horizontal edges).
    auto fixes_pose = [&](const EvidenceCount& c) {
      const bool depth_fixed = static_cast<int>(cells.size()) >= o.min_plane_cells ||
                               (photo != nullptr && c.right >= o.min_right_edge_points);
      return depth_fixed && c.across_x >= o.min_edge_points && c.across_y >= o.min_edge_points;
    };
    const EvidenceCount count = CountEvidence(edges);
    const int across_x = count.across_x, across_y = count.across_y, right = count.right;
    if (!fixes_pose(count)) {
      out.why = "too little evidence for the refinement (" + std::to_string(cells.size()) +
                " face cells, " + std::to_string(across_x) + " points on vertical edges, " +
                std::to_string(across_y) + " on horizontal ones" +
                (photo != nullptr ? ", " + std::to_string(right) + " in the right image" : "") +
                ")";
      return out;
    }

    const Eigen::Matrix3d r0 = pose.linear();
    double w[3] = {0.0, 0.0, 0.0};
    double t[3] = {pose.translation().x(), pose.translation().y(), pose.translation().z()};
    // One loss per kind of residual, shared by its blocks (the problem does not own them); the
    // blocks are built here, so Ceres' per-block checks are off.
    ceres::HuberLoss plane_loss(o.plane_loss_sigmas), edge_loss(o.edge_loss_sigmas);
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.disable_all_safety_checks = true;
    // The residual blocks, each kind's weight scaled (for the covariance after the scatter).
    auto add_blocks = [&](ceres::Problem* problem, double plane_scale, double edge_scale,
                          std::vector<ceres::ResidualBlockId>* plane_blocks,
                          std::vector<ceres::ResidualBlockId>* edge_blocks) {
      for (const PlaneCell& cell : cells) {
        const Eigen::Vector3d ray = camera.Ray(cell.u, cell.v);
        auto* cost = new ceres::AutoDiffCostFunction<PlaneCellCost, 1, 3, 3>(new PlaneCellCost{
            r0, {ray.x(), ray.y(), ray.z()}, cell.d, camera.fb, plane_scale / plane_sigma});
        plane_blocks->push_back(problem->AddResidualBlock(cost, &plane_loss, w, t));
      }
      for (const EdgePoint& e : edges) {
        auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 1, 3, 3>(
            new EdgeCost{r0,
                         {e.q.x(), e.q.y(), e.q.z()},
                         {e.e.x(), e.e.y()},
                         {e.g.x(), e.g.y()},
                         camera.f,
                         camera.fy,
                         camera.cx,
                         camera.cy,
                         e.right ? camera.fb : 0.0,
                         edge_scale / edge_sigma});
        edge_blocks->push_back(problem->AddResidualBlock(cost, &edge_loss, w, t));
      }
    };
    ceres::Problem problem(problem_options);
    std::vector<ceres::ResidualBlockId> plane_ids, edge_ids;
    add_blocks(&problem, 1.0, 1.0, &plane_ids, &edge_ids);
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.max_num_iterations = o.max_iterations;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      out.why = "the pose refinement did not converge";
      return out;
    }
    // A model edge whose points lie off the fitted projection as a whole (its image step is
    // another line: a shadow, the beam's edge, a pocket's inner wall) is set aside, the worst
    // first, and the pose solved again without it, while the rest still fixes the pose.
    for (int rejected = 0; rejected < o.max_rejected_edge_groups; ++rejected) {
      const std::vector<double> residuals = ResidualsPx(problem, edge_ids, edge_sigma);
      const double rms_px = RobustSigma(residuals);
      std::map<int, std::pair<double, int>> groups;  // sum, count
      for (size_t i = 0; i < residuals.size(); ++i) {
        auto& g = groups[GroupOf(edges[i])];
        g.first += std::clamp(residuals[i], -3 * rms_px, 3 * rms_px);
        ++g.second;
      }
      int worst = -1;
      double worst_sigmas = 0.0;
      for (const auto& [id, g] : groups) {
        if (g.second < o.min_group_observations) continue;
        const double mean = std::abs(g.first / g.second);
        const double sigmas = mean / (rms_px * std::sqrt(inflation / g.second));
        if (mean > o.edge_group_max_offset_px && sigmas > o.edge_group_max_sigmas &&
            sigmas > worst_sigmas) {
          worst = id;
          worst_sigmas = sigmas;
        }
      }
      if (worst < 0) break;
      std::vector<EdgePoint> kept_edges;
      std::vector<ceres::ResidualBlockId> kept_ids, dropped_ids;
      for (size_t i = 0; i < edges.size(); ++i) {
        if (GroupOf(edges[i]) == worst) {
          dropped_ids.push_back(edge_ids[i]);
        } else {
          kept_edges.push_back(edges[i]);
          kept_ids.push_back(edge_ids[i]);
        }
      }
      if (!fixes_pose(CountEvidence(kept_edges))) break;
      for (ceres::ResidualBlockId id : dropped_ids) problem.RemoveResidualBlock(id);
      edges = std::move(kept_edges);
      edge_ids = std::move(kept_ids);
      for (int i = 0; i < 3; ++i) {
        w[i] = 0.0;
        t[i] = pose.translation()[i];
      }
      ceres::Solve(solver, &problem, &summary);
      if (!summary.IsSolutionUsable()) {
        out.why = "the pose refinement did not converge";
        return out;
      }
    }
    double rotated[3][3];
    ceres::AngleAxisToRotationMatrix(w, &rotated[0][0]);  // column-major
    Eigen::Matrix3d exp_w;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) exp_w(r, c) = rotated[c][r];
    pose.linear() = r0 * exp_w;
    pose.translation() = Eigen::Vector3d(t[0], t[1], t[2]);

    // The residuals' spread in pixels: the weights of the next round, and the covariance's.
    auto spread = [&problem](const std::vector<ceres::ResidualBlockId>& ids, double sigma) {
      return RobustSigma(ResidualsPx(problem, ids, sigma));
    };
    out.plane_rms_px = spread(plane_ids, plane_sigma);
    out.edge_rms_px = spread(edge_ids, edge_sigma);
    out.plane_observations = static_cast<int>(cells.size());
    out.edge_observations = 0;  // in the left image (the candidates')
    for (const EdgePoint& e : edges) out.edge_observations += e.right ? 0 : 1;
    out.edge_candidates = candidates;
    out.edge_points_px.clear();
    for (const EdgePoint& e : edges) {
      if (!e.right) out.edge_points_px.emplace_back(e.e.x(), e.e.y());
    }

    const bool last = round + 1 >= std::max(1, o.rounds);
    if (!last) {
      plane_sigma = std::max(out.plane_rms_px, o.round_sigma_floor_share * o.plane_sigma_px);
      edge_sigma = std::max(out.edge_rms_px, o.round_sigma_floor_share * o.edge_sigma_px);
      continue;
    }
    // The scatter of the groups' mean residuals (in pixels) against the noise of such means:
    // their chi-square per degree of freedom (1 where there are too few groups to tell).
    auto scatter = [&](const std::vector<ceres::ResidualBlockId>& ids, double sigma, double rms_px,
                       const std::function<int(size_t)>& group_of) {
      if (!o.group_scatter_inflation || ids.empty() || !(rms_px > 0)) return 1.0;
      const std::vector<double> residuals = ResidualsPx(problem, ids, sigma);
      std::map<int, std::pair<double, int>> groups;  // sum, count
      for (size_t i = 0; i < residuals.size(); ++i) {
        // (Clipped at 3 sigma: the loss has set the outliers aside.)
        const double r = std::clamp(residuals[i], -3 * rms_px, 3 * rms_px);
        auto& g = groups[group_of(i)];
        g.first += r;
        ++g.second;
      }
      double chi2 = 0.0;
      int used = 0;
      for (const auto& [id, g] : groups) {
        if (g.second < o.min_group_observations) continue;
        const double mean = g.first / g.second;
        chi2 += mean * mean * g.second / (rms_px * rms_px * inflation);
        ++used;
      }
      // (Three of the pose's parameters are fitted to each kind: the plane's offset and tilts,
      // the edges' lateral, vertical and depth shifts.)
      const int dof = used - 3;
      return dof >= 2 ? std::max(1.0, chi2 / dof) : 1.0;
    };
    const double plane_scatter =
        scatter(plane_ids, plane_sigma, out.plane_rms_px, [&](size_t i) { return cells[i].part; });
    const double edge_scatter =
        scatter(edge_ids, edge_sigma, out.edge_rms_px, [&](size_t i) { return GroupOf(edges[i]); });
    // Covariance at the solution, re-linearised at w = 0 is the same to first order; with each
    // kind's weight divided by its scatter.
    ceres::Problem scaled(problem_options);
    ceres::Problem* for_covariance = &problem;
    if (plane_scatter > 1.0 || edge_scatter > 1.0) {
      std::vector<ceres::ResidualBlockId> unused_plane, unused_edge;
      add_blocks(&scaled, 1.0 / std::sqrt(plane_scatter), 1.0 / std::sqrt(edge_scatter),
                 &unused_plane, &unused_edge);
      for_covariance = &scaled;
    }
    ceres::Covariance::Options cov_options;
    cov_options.algorithm_type = ceres::DENSE_SVD;
    cov_options.null_space_rank = -1;
    ceres::Covariance covariance(cov_options);
    const std::vector<std::pair<const double*, const double*>> blocks = {{t, t}, {t, w}, {w, w}};
    if (!covariance.Compute(blocks, for_covariance)) {
      out.why = "the pose's covariance could not be computed";
      return out;
    }
    double tt[9], tw[9], ww[9];
    covariance.GetCovarianceBlock(t, t, tt);
    covariance.GetCovarianceBlock(t, w, tw);
    covariance.GetCovarianceBlock(w, w, ww);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        out.covariance(r, c) = tt[3 * r + c];
        out.covariance(r, 3 + c) = tw[3 * r + c];
        out.covariance(3 + c, r) = tw[3 * r + c];
        out.covariance(3 + r, 3 + c) = ww[3 * r + c];
      }
    }
  }
  out.camera_from_pallet = pose;
  out.ok = out.covariance.allFinite();
  if (!out.ok) out.why = "the pose's covariance is not finite";
  return out;
}

}  // namespace pallet::locate
