#pragma once

// The locate pipeline's pose refinement: Ceres on the face's disparities and its edges, from the
// template's (or the edge alignment's) pose, with the covariance of the solution.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/pose.h"
#include "pallet/core/rectified_camera.h"
#include "pallet/locate/photo_evidence.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/point_cloud.h"

namespace pallet {

// Ceres refinement of the full camera_from_pallet: the face's disparities, averaged in cells,
// against the plane's predicted disparity, and sub-pixel intensity edges along the model's
// solid/void boundaries against their projection, with robust losses; the covariance of the
// solution (ceres::Covariance) gives the reported 1-sigma.
struct PoseRefinementOptions {
  bool enabled = true;
  // Face cells of about this size on the face (so the long side at HD1080 has as many as the
  // short side at HD720).
  double plane_cell_mm = 16.0;
  // The face cells lie inside the solid parts, inset by cell_inset_px pixels' footprint plus
  // cell_inset_mm: the depth stage's blocks and tile planes blur each edge over a few pixels.
  double cell_inset_px = 3.0;
  double cell_inset_mm = 3.0;
  // Edge points: one every edge_spacing_mm along each model edge, searched up to
  // edge_search_px across it (later_round_edge_search_px from the second round on, near the
  // refined edges) on a profile averaged over
  // 2 * edge_half_length_px + 1 pixels along it; none nearer a corner than edge_corner_px.
  double edge_spacing_mm = 7.0;
  double edge_search_px = 4.0;
  double later_round_edge_search_px = 2.0;
  int edge_half_length_px = 3;
  double edge_corner_px = 4.0;
  // The edge's step (the difference of the profile's averages on its two sides, 8-bit grey
  // levels) must be at least this.
  double min_edge_step_grey = 3.0;
  // From the edge-aligned pose (EdgeAlignmentOptions), where the images' noise is known: a step
  // of this many sigmas of the profile's noise is enough (a dim frame's edges).
  double min_edge_step_sigmas = 4.0;
  // Robust losses (Huber) in units of the residual's sigma.
  double plane_loss_sigmas = 3.0;
  double edge_loss_sigmas = 3.0;
  // Noise of one observation before the a-posteriori scaling: a cell's mean disparity, an edge
  // point's position.
  double plane_sigma_px = 0.05;
  double edge_sigma_px = 0.2;
  // Fewer face cells than min_plane_cells (or, from the edge-aligned pose, fewer right-image
  // edge points than min_right_edge_points) leave the depth unmeasured, and fewer than
  // min_edge_points on the vertical or on the horizontal edges x or y: the pose stays coarse.
  int min_plane_cells = 10;
  int min_right_edge_points = 8;
  int min_edge_points = 4;
  int rounds = 2;  // edge search and solve, repeated from the refined pose
  // Between rounds, the observations' sigma is the last round's RMS residual, but not below this
  // share of plane_sigma_px / edge_sigma_px (a round that fits too well must not make the next
  // one's weights extreme).
  double round_sigma_floor_share = 0.2;
  int max_iterations = 15;
  // Errors that do not average out over the observations (the disparity's residual bias, the
  // edge profiles that the pockets' inner surfaces shape): added in quadrature to the
  // covariance's 1-sigma. Set from the spread of the errors over locate_accuracy_table's sweep
  // (docs/RESULTS.md), so that about 95% of errors fall within 2 sigma; the vertical one again
  // on the band-limited renderer's frames (0.07 mm before: 99.5% / 100% of the sweep's vertical
  // errors within 2 sigma there).
  double sigma_floor_lateral_mm = 0.04;
  double sigma_floor_vertical_mm = 0.05;
  double sigma_floor_depth_mm = 0.04;
  double sigma_floor_yaw_deg = 0.003;
  // Observations within a tile of the stereo stage share its plane, so their errors are
  // correlated: the covariance is multiplied by the face cells per tile, (tile / cell)^2 in
  // pixels with the depth stage's DisparityOptions::tile_size_px (about 7 on the short side at
  // HD720, 3.5 on the long side at HD1080), and at least min_correlation_inflation. (A constant 4,
  // the long side's, left the short side's depth and yaw 1-sigma a third too small on the
  // appearance suite: 82-88% of depth errors within 2 sigma.)
  double min_correlation_inflation = 1.0;
  // The observations' errors share biases within a part of the face (its texture, its grain's
  // direction) and along a model edge (what lies beside it): where the mean residuals of the
  // parts (face cells) or of the edges (edge points, per image) scatter more than their noise
  // allows, the covariance is computed with that kind's weight divided by the ratio (their
  // chi-square per degree of freedom, groups of at least min_group_observations; at least 1).
  bool group_scatter_inflation = true;
  int min_group_observations = 3;
  // A model edge's points in one image whose mean residual is more than edge_group_max_offset_px
  // and edge_group_max_sigmas of its noise (the edge points' spread, with the correlation's
  // inflation)
  // lie on another line than the edge: up to max_rejected_edge_groups such groups are set aside,
  // the worst first, and the pose solved again (while the rest still fixes it).
  int max_rejected_edge_groups = 3;
  double edge_group_max_offset_px = 0.5;
  double edge_group_max_sigmas = 4.0;
  void Check() const;
};

namespace locate {

// The Ceres refinement and its covariance.
struct Refinement {
  bool ok = false;
  std::string why;
  Pose camera_from_pallet = Pose::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // (t, rotation)
  int plane_observations = 0;
  int edge_observations = 0;
  int edge_candidates = 0;
  double plane_rms_px = 0.0;
  double edge_rms_px = 0.0;
  double correlation_inflation = 1.0;  // the face cells per tile of the depth stage
  std::vector<cv::Point2f> edge_points_px;
};

// With `photo`, an edge point where the depth stage has no disparity is judged by the images
// through the plane: its solid side must agree with the plane, its void side must not.
// `tile_px` is the depth stage's tile (DisparityOptions::tile_size_px).
Refinement RefinePose(const PoseRefinementOptions& options, const PalletFace& face,
                      const Camera& camera, const cv::Mat& left, const OrganizedCloud& cloud,
                      double on_plane_mm, int tile_px, const Pose& coarse,
                      const PhotoEvidence* photo = nullptr);

}  // namespace locate
}  // namespace pallet
