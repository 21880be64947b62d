#pragma once

// Segment-plane completion: the last step of the depth stage. Block matching cannot measure a
// pixel whose window holds no more texture than noise (a painted board, grain running along the
// epipolar lines, a dim face), yet such a pixel usually lies on a surface that the matcher did
// measure elsewhere: its edges, a knot, a stamp. The left image is cut into segments bounded by
// intensity edges (edges against the image noise, so a faint texture splits nothing while a
// pocket's border or a board's gap does); in each segment a disparity plane is fitted to its
// measured pixels, and the unmeasured pixels inside the span of those measurements, of the
// grey levels those measurements have, take the plane's disparity where the right image warped
// by it agrees with the left one within the noise. Such pixels are marked as completed: their
// disparity is the surface's plane, not a match of their own.
#include <opencv2/core.hpp>

namespace pallet {

struct SegmentCompletionOptions {
  // Off by default: on the appearance bench it adds 5-10 points of valid face pixels at
  // 3 ms (HD720) / 8 ms (HD1080) more per frame (docs/RESULTS.md, issue 15).
  bool enabled = false;
  // An edge: the gradient of the left image smoothed by a Gaussian of edge_smoothing_px,
  // above edge_noise_sigmas times that gradient's standard deviation for pure image noise at the
  // pixel's grey level, and at least min_edge_grey_per_px (8-bit grey levels per pixel). Edges
  // are widened by edge_dilation_px before the segments are cut.
  double edge_smoothing_px = 1.0;
  double edge_noise_sigmas = 5.0;
  double min_edge_grey_per_px = 0.75;
  int edge_dilation_px = 1;
  // A segment is completed when at least min_measured_pixels of its pixels were measured and
  // at least min_inlier_share of them lie within plane_inlier_px of its least-squares plane.
  // And where the mean grey level of those inliers is at least min_grey_to_noise times the
  // image noise's standard deviation there: on a dimmer face, the step to a void half as bright
  // drowns in the noise, the edge breaks up and the segment would run into the pocket.
  int min_measured_pixels = 40;
  double min_grey_to_noise = 16.0;
  double plane_inlier_px = 0.5;
  double min_inlier_share = 0.85;
  // A pixel is completed only inside the bounding box of the segment's inlier measurements,
  // widened by span_margin_px (no extrapolation), with a grey level within grey_margin_sigmas
  // standard deviations (of the measured pixels' grey levels, plus the noise) of their mean.
  // Nor farther than max_fill_distance_px from the nearest such measurement.
  int span_margin_px = 2;
  double max_fill_distance_px = 15.0;
  double grey_margin_sigmas = 3.0;
  // Photo-consistency at the plane's disparity: over the window of consistency_window_px
  // around the pixel (its candidate pixels), the variance of left minus warped right at most
  // max_residual_ratio times the pair's noise variance (twice the image noise).
  int consistency_window_px = 5;
  double max_residual_ratio = 1.5;

  void Check() const;  // throws std::invalid_argument
};

}  // namespace pallet
