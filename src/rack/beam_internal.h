#pragma once

// The rack beam's stages shared by beam.cc (the locator and the edge's pose), beam_plane.cc (the
// face plane: from the depth stage's disparities and from both images' grey levels) and
// beam_outline.cc (the outline's candidates, its choice and its edge's points).
#include <cmath>
#include <optional>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "pallet/core/rectified_camera.h"
#include "pallet/rack/beam.h"

namespace pallet::beam_internal {

constexpr double kDegPerRad = 180.0 / M_PI;

using Camera = RectifiedCamera;

// A plane in disparity, d = a u + b v + c (u, v in the rectified image), and its 3D normal:
// f B = a f X + b fy Y + (a cx + b cy + c) Z.
inline Eigen::Vector3d PlaneNormal(const Camera& cam, const Eigen::Vector3d& abc) {
  return {abc[0] * cam.f, abc[1] * cam.fy, abc[0] * cam.cx + abc[1] * cam.cy + abc[2]};
}

inline double PlaneAt(const Eigen::Vector3d& abc, double u, double v) {
  return abc[0] * u + abc[1] * v + abc[2];
}

// A line of the image, v = m u + k.
struct Line {
  double m = 0, k = 0;
  double At(double u) const { return m * u + k; }
};

// What one frame gives the stages: the rectified images (CV_32F, full size, rows `rows` filled,
// grey levels times `scale` on the 8-bit scale), the window and the depth stage's disparities.
struct BeamFrame {
  const Camera& cam;
  cv::Rect roi;
  const cv::Mat& left;
  const cv::Mat& right;
  cv::Range rows;
  double scale = 1.0;
  const cv::Mat& disparity;  // roi size
  const cv::Mat& valid;
  // The images the face plane is fitted on: smoothed, so that the fit follows the face's
  // texture and not the sensor's noise (whose steps would pass for information).
  const cv::Mat& photo_left;
  const cv::Mat& photo_right;
  double saturated_grey = 250.0;  // 8-bit scale (BeamOptions::saturated_grey)
};

// The cluster-robust covariance of a least-squares fit (errors correlated within a cluster,
// independent between clusters): (X'X)^-1 (sum_c g_c g_c') (X'X)^-1 G / (G - 1), g_c the sum of
// x e over the cluster.
template <int N>
inline Eigen::Matrix<double, N, N> ClusterCovariance(
    const Eigen::Matrix<double, N, N>& xtx, const std::vector<Eigen::Matrix<double, N, 1>>& g) {
  Eigen::Matrix<double, N, N> meat = Eigen::Matrix<double, N, N>::Zero();
  for (const auto& c : g) meat += c * c.transpose();
  const Eigen::Matrix<double, N, N> bread = xtx.inverse();
  const double clusters = static_cast<double>(g.size());
  const double correction = clusters > 1 ? clusters / (clusters - 1) : 1.0;
  return bread * meat * bread * correction;
}

struct Sample {
  float u, v, d;
};

struct Candidate {
  Line line;
  double mean_step = 0;  // signed: > 0 brighter below
};

struct PhotometricPlane {
  Eigen::Vector3d abc = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double zncc = 0;
};

// The outline chosen: its index into the candidates, the face plane fitted below it, the band it
// was fitted on, its edge's line and the points on it.
struct Outline {
  size_t index = 0;
  PhotometricPlane plane;
  std::vector<cv::Point> band;
  Line line;
  std::vector<Eigen::Vector2d> points;
};

struct OutlineSearch {
  std::optional<Outline> outline;
  size_t most_edge_columns = 0;  // of the candidates with a face below them but no line
  double best_seen = 0;          // the best band agreement of any candidate
};

// --- beam_plane.cc

std::vector<Sample> ValidSamples(const BeamFrame& f);

// RANSAC over the valid disparities for a plane facing the camera.
std::optional<Eigen::Vector3d> DepthStagePlane(const BeamOptions& o, const BeamFrame& f,
                                               const std::vector<Sample>& samples);

// The pixels of a band below (or above) a line: rows from `from` to `to` px below it.
std::vector<cv::Point> BandPixels(const BeamFrame& f, const Line& line, double from, double to,
                                  int margin_px);

// The normalised cross-correlation of the pixels' horizontal grey-level steps (over two
// columns) with the right image's through the plane. Horizontal steps: structure that runs
// along the rows (shading that changes from row to row, a band's own edges) is the same at any
// disparity and must not pass for a match.
double PlaneZncc(const BeamFrame& f, const std::vector<cv::Point>& pixels,
                 const Eigen::Vector3d& abc, int step = 1);

// PlaneZncc per run of `segment_px` columns of the pixels (those with at least 16 of them), the
// median over the runs: a strip's agreement as most of its length has it, not as its most
// contrasted part (a small box on the beam, its face on the beam's plane, is a few per cent of
// the strip above the beam's edge and would give a whole strip's ZNCC its own); 0 for none.
double MedianPlaneZncc(const BeamFrame& f, const std::vector<cv::Point>& pixels,
                       const Eigen::Vector3d& abc, int segment_px);

// Gauss-Newton on the band's grey levels: L(u, v) = gain R(u - d(u, v), v) + offset, with Huber
// weights; the covariance of (a, b, c) cluster-robust over tiles.
PhotometricPlane AlignPlane(const BeamOptions& o, const BeamFrame& f,
                            const std::vector<cv::Point>& pixels, const Eigen::Vector3d& seed);

// A seed for the band's plane without the depth stage's: the best agreement over the window's
// disparities (half pixels) and yaws up to max_face_tilt_deg (the band subsampled).
Eigen::Vector3d SweepSeed(const BeamOptions& o, const BeamFrame& f,
                          const std::vector<cv::Point>& pixels, double min_d, double max_d);

// --- beam_outline.cc

// Lines across the window by their mean step, the strongest per row and polarity, kept where
// they are local peaks strong enough; top to bottom.
std::vector<Candidate> OutlineCandidates(const BeamOptions& o, const BeamFrame& f);

// Per column, the outline's step of the candidate's polarity within edge_search_px of its line,
// to a sub-pixel row.
std::vector<Eigen::Vector2d> EdgePoints(const BeamOptions& o, const BeamFrame& f,
                                        const Candidate& c);

// A line through the points: least squares, then again without those beyond 4 x `outlier`,
// then beyond `outlier`; the points kept in *kept.
bool FitLine(const std::vector<Eigen::Vector2d>& points, double outlier, Line* line,
             std::vector<Eigen::Vector2d>* kept);

// From the bottom up: a line inside the face has face above it, the face's lower edge none below
// it; the outline is the lowest with the face below and something else above (a line in the
// background above the beam may pass too, and is higher).
OutlineSearch FindOutline(const BeamOptions& o, const BeamFrame& f,
                          const std::vector<Candidate>& candidates,
                          const std::optional<Eigen::Vector3d>& seed, double expected_z,
                          const SearchWindow& window);

// The edge's columns where something nearer than the face lies just above the outline: the depth
// stage measured it, or the rows above agree best, as a peak, through a plane parallel to the
// face and hidden_min_nearer_mm to hidden_max_nearer_mm nearer (per run of strip_segment_px).
int HiddenColumns(const BeamOptions& o, const BeamFrame& f, const Outline& outline);

// The share of the band that the depth stage measured on the plane (for the record).
double MeasuredShare(const BeamOptions& o, const BeamFrame& f, const Outline& outline);

// A line above the outline by the top's height in the image, with its own points on a line: the
// top's rear edge, and the outline its front edge.
bool FrontEdgeSeen(const BeamOptions& o, const BeamFrame& f,
                   const std::vector<Candidate>& candidates, const Outline& outline,
                   size_t min_columns);

// Where the face's texture starts below the outline (px; negative above it): the first row,
// interpolated, from 4 rows above the outline down, whose agreement through the face plane
// reaches half the band's below it (the median of rows 4 to 8 below the outline). Empty where
// the rows below agree too little to tell.
std::optional<double> FaceStartPx(const BeamOptions& o, const BeamFrame& f, const Outline& outline,
                                  int margin_px);

// --- beam_uprights.cc

// The uprights beside the slot of a beam found (result->camera_from_beam set), and the free
// width between them (BeamOptions::find_uprights); `scale` takes the images' grey levels to
// the 8-bit scale.
void FindUprights(const BeamOptions& o, const StereoMatcher& stereo, const cv::Mat& left,
                  const cv::Mat& right, double scale, BeamResult* result);

}  // namespace pallet::beam_internal
