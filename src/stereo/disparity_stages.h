#pragma once

// Internal to the depth stage (ComputeDisparity, src/stereo/disparity.cc): the work area, the
// tile planes, and the stages that the kernel files implement (disparity_sad.cc: the gradient SAD
// matcher; disparity_refine.cc: the cross check against fattening, the growing's cross test and
// the tile-plane refinement; disparity_validate.cc: the ZNCC / noise validation, the cleaning of
// matches and the window's grey statistics).
#include <array>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "pallet/stereo/disparity.h"
#include "pallet/stereo/image_noise.h"

namespace pallet::disparity_stages {

// The images and the region the refinement works on: `work` is the search window grown by the
// windows' radius, in the coordinates of `right` (the band of rows ComputeDisparity reads, full
// width); `left` is the work area of the left image.
struct WorkArea {
  cv::Rect work;
  cv::Mat left;   // CV_32F, the work area of the left image (8-bit scale)
  cv::Mat right;  // CV_32F, the rows of the right image that are read (8-bit scale)
};

// A disparity plane of a tile: d(x, y) = a + b (x - x0) + c (y - y0), work-area pixels.
struct TilePlane {
  double a = 0, b = 0, c = 0;
  double x0 = 0, y0 = 0;
  bool ok = false;
  int pixels = 0;  // how many pixels the photometric fit used
  double At(double x, double y) const { return a + b * (x - x0) + c * (y - y0); }
};

// Refines every valid pixel's disparity to its tile's plane (or the nearer of two planes).
// Keeps, per tile, the planes for the growing step.
struct TileGrid {
  int size = 16;
  int tiles_x = 0;
  std::vector<std::array<TilePlane, 2>> planes;
  const std::array<TilePlane, 2>& At(int x, int y) const {
    return planes[(y / size) * tiles_x + x / size];
  }
};

// The largest grey level of an image (CV_32F) and the mean and spread of its grey levels.
struct GreyStats {
  double max = 0, mean = 0, stddev = 0;
};

// Whether pixel (x, y) of the work area matches at disparity d on its cross-shaped support
// (disparity_refine.cc).
bool CrossMatches(const DisparityOptions& o, const WorkArea& a, const NoiseModel* noise, int x,
                  int y, float d);

// Removes the valid pixels at the valid region's border whose cross does not match: the block
// matcher's fattening into voids (disparity_refine.cc).
void RemoveFattening(const DisparityOptions& o, const WorkArea& a, const cv::Mat& disparity,
                     cv::Mat* valid);

// Refines every valid pixel's disparity to its tile's plane (disparity_refine.cc).
TileGrid RefineByTilePlanes(const DisparityOptions& o, const WorkArea& area, cv::Mat* disparity,
                            cv::Mat* valid_mask);

// The gradient SAD matcher on the rows of `out` (disparity_sad.cc).
void MatchGradientSad(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                      double scale, int min_d, int num_d, const cv::Rect& out, cv::Mat* disparity,
                      cv::Mat* valid);

// Keeps the matches whose windows agree through their disparity (ZNCC, or within the images'
// noise) and, with `coarse`, agree with the coarse level (disparity_validate.cc).
void Validate(const DisparityOptions& o, const WorkArea& area, const cv::Mat& disparity,
              const cv::Rect& keep, const NoiseModel& noise, const cv::Mat& coarse, cv::Mat* valid,
              DisparityMap* map);

// Speckles and disparities outside [lowest, highest] taken out (disparity_validate.cc).
void CleanMatches(const DisparityOptions& o, bool speckles, float lowest, float highest,
                  cv::Mat* disparity, cv::Mat* valid);

GreyStats Stats(const cv::Mat& image);  // disparity_validate.cc

// Grows the valid region ring by ring into invalid pixels whose cross matches at the disparity
// `hypothesis(x, y, neighbour_mean)` proposes (NaN: none): face pixels that block matching lost at
// depth edges.
template <typename Hypothesis>
void GrowValid(const DisparityOptions& o, const WorkArea& a, const NoiseModel* noise,
               const Hypothesis& hypothesis, cv::Mat* disparity, cv::Mat* valid) {
  const int rows = valid->rows, cols = valid->cols;
  std::vector<cv::Point> frontier;
  // The first ring: invalid pixels with a valid 4-neighbour, row by row.
  std::vector<uint8_t> touches(cols);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* v = valid->ptr<uint8_t>(y);
    const uint8_t* up = valid->ptr<uint8_t>(std::max(y - 1, 0));
    const uint8_t* down = valid->ptr<uint8_t>(std::min(y + 1, rows - 1));
    // The row itself stands in for a missing row above or below (it is invalid where this
    // matters); the end columns have one horizontal neighbour.
    touches[0] = static_cast<uint8_t>(~v[0] & ((cols > 1 ? v[1] : 0) | up[0] | down[0]));
    for (int x = 1; x + 1 < cols; ++x) {
      touches[x] = static_cast<uint8_t>(~v[x] & (v[x - 1] | v[x + 1] | up[x] | down[x]));
    }
    if (cols > 1) {
      touches[cols - 1] =
          static_cast<uint8_t>(~v[cols - 1] & (v[cols - 2] | up[cols - 1] | down[cols - 1]));
    }
    for (int x = 0; x < cols; ++x) {
      // Eight columns at a time where none touches (most of a row).
      if (x + 8 <= cols) {
        uint64_t eight;
        std::memcpy(&eight, &touches[x], sizeof(eight));
        if (eight == 0) {
          x += 7;
          continue;
        }
      }
      if (touches[x]) frontier.emplace_back(x, y);
    }
  }
  // The ring (1, 2, ...) in which a pixel was last queued: each is queued once per ring.
  cv::Mat queued(rows, cols, CV_8U, cv::Scalar(0));
  std::vector<float> verdict;
  std::vector<cv::Point> accepted, next;
  for (int ring = 0; ring < o.grow_iterations && !frontier.empty(); ++ring) {
    // Each candidate's verdict depends only on the region before this ring: decide them side
    // by side, then apply.
    verdict.assign(frontier.size(), std::numeric_limits<float>::quiet_NaN());
    cv::parallel_for_(cv::Range(0, static_cast<int>(frontier.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        const cv::Point& p = frontier[i];
        float sum = 0;
        int n = 0;
        const int q[4][2] = {{p.x - 1, p.y}, {p.x + 1, p.y}, {p.x, p.y - 1}, {p.x, p.y + 1}};
        for (const auto& c : q) {
          if (c[0] < 0 || c[1] < 0 || c[0] >= cols || c[1] >= rows) continue;
          if (!valid->at<uint8_t>(c[1], c[0])) continue;
          sum += disparity->at<float>(c[1], c[0]);
          ++n;
        }
        if (n == 0) continue;
        const float d = hypothesis(p.x, p.y, sum / n);
        if (std::isfinite(d) && CrossMatches(o, a, noise, p.x, p.y, d)) verdict[i] = d;
      }
    });
    accepted.clear();
    for (size_t i = 0; i < frontier.size(); ++i) {
      if (!std::isfinite(verdict[i])) continue;
      const cv::Point& p = frontier[i];
      valid->at<uint8_t>(p) = 255;
      disparity->at<float>(p) = verdict[i];
      accepted.push_back(p);
    }
    // The next ring: the invalid 4-neighbours of the accepted pixels (which touch those).
    const uint8_t stamp = static_cast<uint8_t>(ring + 1);  // grow_iterations <= 255
    next.clear();
    for (const cv::Point& p : accepted) {
      const int q[4][2] = {{p.x - 1, p.y}, {p.x + 1, p.y}, {p.x, p.y - 1}, {p.x, p.y + 1}};
      for (const auto& c : q) {
        if (c[0] < 0 || c[1] < 0 || c[0] >= cols || c[1] >= rows) continue;
        uint8_t& mark = queued.at<uint8_t>(c[1], c[0]);
        if (valid->at<uint8_t>(c[1], c[0]) || mark == stamp) continue;
        mark = stamp;
        next.emplace_back(c[0], c[1]);
      }
    }
    std::swap(frontier, next);
  }
}

}  // namespace pallet::disparity_stages
