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
#include <string>
#include <vector>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"
#include "pose_evidence.h"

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

// One round's least-squares problem: the pose as (R0 Exp(w), t) from the round's start, one
// robust loss per kind of residual shared by its blocks (the problem does not own them); the
// blocks are built here, so Ceres' per-block checks are off.
struct PoseProblem {
  Eigen::Matrix3d r0;
  double w[3] = {0.0, 0.0, 0.0};
  double t[3] = {0.0, 0.0, 0.0};
  ceres::HuberLoss plane_loss, edge_loss;
  ceres::Problem::Options options;

  PoseProblem(const PoseRefinementOptions& o, const Pose& start)
      : r0(start.linear()), plane_loss(o.plane_loss_sigmas), edge_loss(o.edge_loss_sigmas) {
    Restart(start);
    options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    options.disable_all_safety_checks = true;
  }
  void Restart(const Pose& start) {
    for (int i = 0; i < 3; ++i) {
      w[i] = 0.0;
      t[i] = start.translation()[i];
    }
  }
  // The residual blocks of the cells and the edge points, each kind weighted by scale / sigma.
  void AddBlocks(ceres::Problem* problem, const Camera& camera, const std::vector<PlaneCell>& cells,
                 const std::vector<EdgePoint>& edges, double plane_scale, double plane_sigma,
                 double edge_scale, double edge_sigma,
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
  }
  // The solved pose.
  Pose Solved() const {
    double rotated[3][3];
    ceres::AngleAxisToRotationMatrix(w, &rotated[0][0]);  // column-major
    Eigen::Matrix3d exp_w;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) exp_w(r, c) = rotated[c][r];
    Pose pose = Pose::Identity();
    pose.linear() = r0 * exp_w;
    pose.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    return pose;
  }
};

ceres::Solver::Options SolverOptions(const PoseRefinementOptions& o) {
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = o.max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  return solver;
}

using FixesPose = std::function<bool(const EvidenceCount&)>;

// Per group (by `group_of` of each residual's index): the sum of its residuals, clipped at 3
// `rms_px` (the loss has set the outliers aside), and their count.
using GroupSums = std::map<int, std::pair<double, int>>;
GroupSums SumByGroup(const std::vector<double>& residuals, double rms_px,
                     const std::function<int(size_t)>& group_of) {
  GroupSums groups;
  for (size_t i = 0; i < residuals.size(); ++i) {
    auto& g = groups[group_of(i)];
    g.first += std::clamp(residuals[i], -3 * rms_px, 3 * rms_px);
    ++g.second;
  }
  return groups;
}

// A model edge whose points lie off the fitted projection as a whole (its image step is another
// line: a shadow, the beam's edge, a pocket's inner wall) is set aside, the worst first, and the
// pose solved again without it (from `start`), while the rest still fixes the pose. False when
// a solve fails.
bool RejectEdgeGroups(const PoseRefinementOptions& o, double inflation, double edge_sigma,
                      const FixesPose& fixes_pose, const Pose& start,
                      const ceres::Solver::Options& solver, PoseProblem* pp,
                      ceres::Problem* problem, std::vector<EdgePoint>* edges,
                      std::vector<ceres::ResidualBlockId>* edge_ids) {
  for (int rejected = 0; rejected < o.max_rejected_edge_groups; ++rejected) {
    const std::vector<double> residuals = ResidualsPx(*problem, *edge_ids, edge_sigma);
    const double rms_px = RobustSigma(residuals);
    const GroupSums groups =
        SumByGroup(residuals, rms_px, [&](size_t i) { return GroupOf((*edges)[i]); });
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
    if (worst < 0) return true;
    std::vector<EdgePoint> kept_edges;
    std::vector<ceres::ResidualBlockId> kept_ids, dropped_ids;
    for (size_t i = 0; i < edges->size(); ++i) {
      if (GroupOf((*edges)[i]) == worst) {
        dropped_ids.push_back((*edge_ids)[i]);
      } else {
        kept_edges.push_back((*edges)[i]);
        kept_ids.push_back((*edge_ids)[i]);
      }
    }
    if (!fixes_pose(CountEvidence(kept_edges))) return true;
    for (ceres::ResidualBlockId id : dropped_ids) problem->RemoveResidualBlock(id);
    *edges = std::move(kept_edges);
    *edge_ids = std::move(kept_ids);
    pp->Restart(start);
    ceres::Solver::Summary summary;
    ceres::Solve(solver, problem, &summary);
    if (!summary.IsSolutionUsable()) return false;
  }
  return true;
}

// The scatter of the groups' mean residuals (in pixels) against the noise of such means: their
// chi-square per degree of freedom (1 where there are too few groups to tell).
double GroupScatter(const PoseRefinementOptions& o, ceres::Problem& problem,
                    const std::vector<ceres::ResidualBlockId>& ids, double sigma, double rms_px,
                    double inflation, const std::function<int(size_t)>& group_of) {
  if (!o.group_scatter_inflation || ids.empty() || !(rms_px > 0)) return 1.0;
  const std::vector<double> residuals = ResidualsPx(problem, ids, sigma);
  const GroupSums groups = SumByGroup(residuals, rms_px, group_of);
  double chi2 = 0.0;
  int used = 0;
  for (const auto& [id, g] : groups) {
    if (g.second < o.min_group_observations) continue;
    const double mean = g.first / g.second;
    chi2 += mean * mean * g.second / (rms_px * rms_px * inflation);
    ++used;
  }
  // (Three of the pose's parameters are fitted to each kind: the plane's offset and tilts, the
  // edges' lateral, vertical and depth shifts.)
  const int dof = used - 3;
  return dof >= 2 ? std::max(1.0, chi2 / dof) : 1.0;
}

// The covariance of (t, w) at the solution of `problem` into `covariance`; false when it cannot
// be computed.
bool PoseCovariance(ceres::Problem* problem, PoseProblem* pp,
                    Eigen::Matrix<double, 6, 6>* covariance) {
  ceres::Covariance::Options cov_options;
  cov_options.algorithm_type = ceres::DENSE_SVD;
  cov_options.null_space_rank = -1;
  ceres::Covariance c(cov_options);
  double* t = pp->t;
  double* w = pp->w;
  const std::vector<std::pair<const double*, const double*>> blocks = {{t, t}, {t, w}, {w, w}};
  if (!c.Compute(blocks, problem)) return false;
  double tt[9], tw[9], ww[9];
  c.GetCovarianceBlock(t, t, tt);
  c.GetCovarianceBlock(t, w, tw);
  c.GetCovarianceBlock(w, w, ww);
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) {
      (*covariance)(r, col) = tt[3 * r + col];
      (*covariance)(r, 3 + col) = tw[3 * r + col];
      (*covariance)(3 + col, r) = tw[3 * r + col];
      (*covariance)(3 + r, 3 + col) = ww[3 * r + col];
    }
  }
  return true;
}

std::string TooLittleEvidence(size_t cells, const EvidenceCount& count, bool photo) {
  return "too little evidence for the refinement (" + std::to_string(cells) + " face cells, " +
         std::to_string(count.across_x) + " points on vertical edges, " +
         std::to_string(count.across_y) + " on horizontal ones" +
         (photo ? ", " + std::to_string(count.right) + " in the right image" : "") + ")";
}

}  // namespace

Refinement RefinePose(const PoseRefinementOptions& o, const PalletFace& face, const Camera& camera,
                      const cv::Mat& left, const OrganizedCloud& cloud, double on_plane_mm,
                      int tile_px, const Pose& coarse, const PhotoEvidence* photo) {
  Refinement out;
  out.camera_from_pallet = coarse;
  const PoseEvidence evidence(o, face, camera, left, cloud, on_plane_mm, photo);
  // The face cells per tile of the depth stage, at the coarse pose's distance.
  const double cell_px = evidence.CellPx(coarse);
  out.correlation_inflation =
      std::max(o.min_correlation_inflation, std::pow(tile_px / cell_px, 2.0));
  const double inflation = out.correlation_inflation;
  double plane_sigma = o.plane_sigma_px, edge_sigma = o.edge_sigma_px;
  const ceres::Solver::Options solver = SolverOptions(o);
  Pose pose = coarse;
  for (int round = 0; round < std::max(1, o.rounds); ++round) {
    const std::vector<PlaneCell> cells = evidence.PlaneCells(pose);
    int candidates = 0;
    // The first round searches from the coarse pose, the later ones near the refined edges.
    const double search_px =
        round == 0 ? o.edge_search_px : std::min(o.edge_search_px, o.later_round_edge_search_px);
    std::vector<EdgePoint> edges = evidence.EdgePoints(pose, search_px, &candidates);
    // Whether the face cells and these edge points fix the pose: the depth (cells, or the right
    // image's points) and x and y (points on vertical and on horizontal edges).
    const FixesPose fixes_pose = [&](const EvidenceCount& c) {
      const bool depth_fixed = static_cast<int>(cells.size()) >= o.min_plane_cells ||
                               (photo != nullptr && c.right >= o.min_right_edge_points);
      return depth_fixed && c.across_x >= o.min_edge_points && c.across_y >= o.min_edge_points;
    };
    const EvidenceCount count = CountEvidence(edges);
    if (!fixes_pose(count)) {
      out.why = TooLittleEvidence(cells.size(), count, photo != nullptr);
      return out;
    }
    PoseProblem pp(o, pose);
    ceres::Problem problem(pp.options);
    std::vector<ceres::ResidualBlockId> plane_ids, edge_ids;
    pp.AddBlocks(&problem, camera, cells, edges, 1.0, plane_sigma, 1.0, edge_sigma, &plane_ids,
                 &edge_ids);
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    if (!summary.IsSolutionUsable() ||
        !RejectEdgeGroups(o, inflation, edge_sigma, fixes_pose, pose, solver, &pp, &problem, &edges,
                          &edge_ids)) {
      out.why = "the pose refinement did not converge";
      return out;
    }
    pose = pp.Solved();

    // The residuals' spread in pixels: the weights of the next round, and the covariance's.
    out.plane_rms_px = RobustSigma(ResidualsPx(problem, plane_ids, plane_sigma));
    out.edge_rms_px = RobustSigma(ResidualsPx(problem, edge_ids, edge_sigma));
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
    const double plane_scatter = GroupScatter(o, problem, plane_ids, plane_sigma, out.plane_rms_px,
                                              inflation, [&](size_t i) { return cells[i].part; });
    const double edge_scatter =
        GroupScatter(o, problem, edge_ids, edge_sigma, out.edge_rms_px, inflation,
                     [&](size_t i) { return GroupOf(edges[i]); });
    // Covariance at the solution, re-linearised at w = 0 is the same to first order; with each
    // kind's weight divided by its scatter.
    ceres::Problem scaled(pp.options);
    ceres::Problem* for_covariance = &problem;
    if (plane_scatter > 1.0 || edge_scatter > 1.0) {
      std::vector<ceres::ResidualBlockId> unused_plane, unused_edge;
      pp.AddBlocks(&scaled, camera, cells, edges, 1.0 / std::sqrt(plane_scatter), plane_sigma,
                   1.0 / std::sqrt(edge_scatter), edge_sigma, &unused_plane, &unused_edge);
      for_covariance = &scaled;
    }
    if (!PoseCovariance(for_covariance, &pp, &out.covariance)) {
      out.why = "the pose's covariance could not be computed";
      return out;
    }
  }
  out.camera_from_pallet = pose;
  out.ok = out.covariance.allFinite();
  if (!out.ok) out.why = "the pose's covariance is not finite";
  return out;
}

}  // namespace pallet::locate
