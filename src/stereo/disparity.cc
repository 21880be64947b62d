#include "pallet/stereo/disparity.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"
#include "../core/require.h"
#include "../core/side_by_side.h"
#include "../core/steady_clock.h"
#include "../core/vector_clones.h"
#include "disparity_stages.h"
#include "pallet/stereo/image_noise.h"
#include "segment_completion.h"
#include "speckle_filter.h"

namespace pallet {

using namespace disparity_stages;

namespace {

constexpr char kDisparity[] = "disparity: ";  // what Check()'s errors begin with

// How far the work area reaches beyond the search window.
int WorkMargin(const DisparityOptions& o) {
  return std::max(o.refine_window_px / 2, o.arm_max_length_px) + 1;
}

// The side of the box around a pixel over which the full-size level's valid share decides
// whether the coarse level may seed it (a few blocks' width).
constexpr int kCoarseDensityPx = 15;

// The coarse level's options: the same settings one level fewer, without the sub-pixel
// refinement, the growing and the plane completion (the full-size level refines what the coarse
// one seeds; its fattening check and validation stay).
DisparityOptions CoarseOptions(const DisparityOptions& o) {
  DisparityOptions c = o;
  c.coarse_levels = o.coarse_levels - 1;
  c.subpixel_refinement = false;
  c.grow_iterations = 0;
  c.completion.enabled = false;  // the coarse level seeds matches, not planes
  return c;
}

cv::Rect HalfRect(const cv::Rect& r) {
  return cv::Rect(cv::Point(r.x / 2, r.y / 2), cv::Point((r.br().x + 1) / 2, (r.br().y + 1) / 2));
}

// The coarse level's disparities for the work area `work` (image coordinates) at full size:
// twice the disparity of the coarse pixel that holds each pixel, NaN where that one is invalid
// (or the coarse level could not run: its window black or textureless at that size).
cv::Mat CoarseDisparity(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                        const SearchWindow& window, const cv::Rect& work) {
  const DisparityOptions c = CoarseOptions(o);
  const cv::Size half(left.cols / 2, left.rows / 2);
  SearchWindow w = window;
  w.roi_px = HalfRect(window.roi_px) & cv::Rect(cv::Point(0, 0), half);
  w.min_disparity_px = window.min_disparity_px / 2;
  w.max_disparity_px = window.max_disparity_px / 2;
  cv::Mat out(work.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  if (w.roi_px.area() == 0) return out;
  // Only the rows the coarse level reads are made (the rest stays as allocated, unread).
  const cv::Range rows = RowsRead(c, w.roi_px, half.height);
  cv::Mat half_left(half, CV_32F), half_right(half, CV_32F);
  const cv::Rect fine(0, 2 * rows.start, 2 * half.width, 2 * rows.size());
  const cv::Rect coarse(0, rows.start, half.width, rows.size());
  SideBySide(
      [&] { cv::resize(left(fine), half_left(coarse), coarse.size(), 0, 0, cv::INTER_AREA); },
      [&] { cv::resize(right(fine), half_right(coarse), coarse.size(), 0, 0, cv::INTER_AREA); });
  DisparityMap map;
  std::string error;
  if (!ComputeDisparity(c, half_left, half_right, w, &map, &error)) return out;
  // A coarse pixel is used where its 3 x 3 neighbours are all valid and within
  // coarse_smoothness_px (at full size) of each other: a coarse block blurs depth edges and
  // slanted surfaces (a pocket's walls, the deck's underside seen edge-on) into its neighbours,
  // but not a face.
  const cv::Rect& roi = map.roi_px;
  const cv::Mat& d = map.disparity_px;
  cv::Mat lo, hi;
  cv::erode(d, lo, cv::Mat::ones(3, 3, CV_8U), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
            cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  cv::dilate(d, hi, cv::Mat::ones(3, 3, CV_8U), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
             cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  // (Whether NaN takes part in a float minimum is not defined: the valid mask is eroded on its
  // own.)
  cv::Mat all_valid = d == d;
  cv::erode(all_valid, all_valid, cv::Mat::ones(3, 3, CV_8U), cv::Point(-1, -1), 1,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  const float smooth = static_cast<float>(o.coarse_smoothness_px / 2);
  // Each usable coarse pixel, at full size (twice its disparity), then spread over the 2 x 2
  // full-size pixels it holds.
  cv::Mat usable(roi.size(), CV_32F);
  for (int cy = 0; cy < roi.height; ++cy) {
    const float* dr = d.ptr<float>(cy);
    const float* lr = lo.ptr<float>(cy);
    const float* hr = hi.ptr<float>(cy);
    const uint8_t* ok = all_valid.ptr<uint8_t>(cy);
    float* u = usable.ptr<float>(cy);
    for (int cx = 0; cx < roi.width; ++cx) {
      u[cx] = ok[cx] && hr[cx] - lr[cx] <= smooth ? 2.0f * dr[cx]
                                                  : std::numeric_limits<float>::quiet_NaN();
    }
  }
  // The work area's columns that fall on the coarse window, and the coarse column of each.
  std::vector<int> coarse_x(work.width, -1);
  for (int x = 0; x < work.width; ++x) {
    const int cx = (work.x + x) / 2 - roi.x;
    if (cx >= 0 && cx < roi.width) coarse_x[x] = cx;
  }
  for (int y = 0; y < work.height; ++y) {
    const int cy = (work.y + y) / 2 - roi.y;
    if (cy < 0 || cy >= roi.height) continue;
    const float* u = usable.ptr<float>(cy);
    float* o_row = out.ptr<float>(y);
    for (int x = 0; x < work.width; ++x) {
      if (coarse_x[x] >= 0) o_row[x] = u[coarse_x[x]];
    }
  }
  return out;
}

// StereoBM or SGBM (o.matcher) on the 8-bit strip (`scale` to the 8-bit scale), into the work
// area `work_in_strip` of the strip: disparities in px (NaN where invalid) and the valid mask.
void MatchWithOpenCv(const DisparityOptions& o, const cv::Mat& left_strip,
                     const cv::Mat& right_strip, double scale, int min_d, int num_d,
                     const cv::Rect& work_in_strip, cv::Mat* disparity_out, cv::Mat* valid_out) {
  const int r = o.block_size_px / 2;
  const cv::Size work = work_in_strip.size();
  cv::Mat& disparity = *disparity_out;
  cv::Mat& valid = *valid_out;
  cv::Mat full_left8, full_right8;
  left_strip.convertTo(full_left8, CV_8U, scale);
  right_strip.convertTo(full_right8, CV_8U, scale);
  // Every match_row_step-th row only (views with a longer row step): rectified rows stay
  // epipolar lines, and the refinement after this works on every row.
  const int row_step = o.MatchRowStep();
  const cv::Mat left8(full_left8.rows / row_step, full_left8.cols, CV_8U, full_left8.data,
                      full_left8.step * row_step);
  const cv::Mat right8(full_right8.rows / row_step, full_right8.cols, CV_8U, full_right8.data,
                       full_right8.step * row_step);
  // OpenCV's matchers run one thread on a window this small: match the top and the bottom
  // half of the strip side by side (each with the block's reach of rows beyond its half).
  cv::Mat disparity16(left8.size(), CV_16S);
  const int halves = left8.rows >= 64 ? 2 : 1;
  cv::parallel_for_(cv::Range(0, halves), [&](const cv::Range& range) {
    for (int half = range.start; half < range.end; ++half) {
      const int y0 = left8.rows * half / halves, y1 = left8.rows * (half + 1) / halves;
      const cv::Rect rows = cv::Rect(0, y0 - r - 1, left8.cols, y1 - y0 + 2 * r + 2) &
                            cv::Rect(0, 0, left8.cols, left8.rows);
      cv::Mat part;
      if (o.matcher == DisparityOptions::Matcher::kBlockMatching) {
        cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(num_d, o.block_size_px);
        bm->setMinDisparity(min_d);
        bm->setUniquenessRatio(o.uniqueness_ratio_percent);
        bm->setTextureThreshold(o.block_matching.texture_threshold_sum);
        bm->setSpeckleWindowSize(o.speckle_window_px);
        bm->setSpeckleRange(
            static_cast<int>(std::lround(16.0 * o.block_matching.speckle_range_px)));
        bm->setDisp12MaxDiff(o.left_right_max_diff_px);
        bm->compute(left8(rows), right8(rows), part);
      } else {
        const int area = o.block_size_px * o.block_size_px;
        const int p1 = o.semi_global.p1_per_block_px * area,
                  p2 = o.semi_global.p2_per_block_px * area;
        cv::Ptr<cv::StereoSGBM> sgbm =
            cv::StereoSGBM::create(min_d, num_d, o.block_size_px, p1, p2, o.left_right_max_diff_px,
                                   63, o.uniqueness_ratio_percent, o.speckle_window_px,
                                   o.semi_global.speckle_range_px, cv::StereoSGBM::MODE_SGBM_3WAY);
        sgbm->compute(left8(rows), right8(rows), part);
      }
      part(cv::Rect(0, y0 - rows.y, part.cols, y1 - y0))
          .copyTo(disparity16(cv::Rect(0, y0, part.cols, y1 - y0)));
    }
  });
  disparity.create(work, CV_32F);
  valid.create(work, CV_8U);
  const int last_row = disparity16.rows - 1;
  for (int y = 0; y < work.height; ++y) {
    // A row between two matched rows takes their mean where both agree within a pixel.
    const int strip_y = y + work_in_strip.y;
    const int y0 = std::min(strip_y / row_step, last_row);
    const int y1 = strip_y % row_step == 0 ? y0 : std::min(y0 + 1, last_row);
    const int16_t* in0 = disparity16.ptr<int16_t>(y0) + work_in_strip.x;
    const int16_t* in1 = disparity16.ptr<int16_t>(y1) + work_in_strip.x;
    float* d = disparity.ptr<float>(y);
    uint8_t* v = valid.ptr<uint8_t>(y);
    for (int x = 0; x < work.width; ++x) {
      const bool ok =
          in0[x] >= min_d * 16 && in1[x] >= min_d * 16 && std::abs(in0[x] - in1[x]) <= 16;
      d[x] = ok ? (in0[x] + in1[x]) / 32.0f : std::numeric_limits<float>::quiet_NaN();
      v[x] = ok ? 255 : 0;
    }
  }
}

// Why the images and the window cannot be matched; empty when they can.
std::string InputProblem(const cv::Mat& left, const cv::Mat& right, const SearchWindow& window) {
  std::ostringstream message;
  if (left.empty() || right.empty() || left.type() != CV_32F || right.type() != CV_32F) {
    return "the stereo images must be single-channel float images";
  }
  if (left.size() != right.size()) {
    message << "the left image is " << left.cols << "x" << left.rows << " but the right one is "
            << right.cols << "x" << right.rows;
    return message.str();
  }
  const cv::Rect roi = window.roi_px;
  if ((roi & cv::Rect(0, 0, left.cols, left.rows)) != roi || roi.area() == 0) {
    return "the search window lies outside the image";
  }
  if (!(window.max_disparity_px > window.min_disparity_px) || !(window.min_disparity_px >= 0)) {
    return "the disparity range is empty or negative";
  }
  return "";
}

// Coarse to fine: the pixels of the work area `work` (image coordinates) left invalid take the
// coarse level's disparity, if it has one, where this level found little around them. Returns
// the coarse level's seeds (NaN elsewhere; empty without a coarse level).
cv::Mat SeedFromCoarseLevel(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                            const SearchWindow& window, const cv::Rect& work, cv::Mat* disparity,
                            cv::Mat* valid) {
  if (o.coarse_levels <= 0) return cv::Mat();
  cv::Mat coarse = CoarseDisparity(o, left, right, window, work);
  // Only where this level found little around the pixel: a surface it matched keeps its own
  // disparities up to its edges (where a coarse block mixes the two sides).
  // (The sum of the valid mask over 15 x 15 boxes, 255 per valid pixel: at most 57375, in 16
  // bits.)
  static_assert(255 * kCoarseDensityPx * kCoarseDensityPx <= 65535, "the sum must fit in 16 bits");
  cv::Mat sum;
  cv::boxFilter(*valid, sum, CV_16U, cv::Size(kCoarseDensityPx, kCoarseDensityPx),
                cv::Point(-1, -1), false, cv::BORDER_REPLICATE);
  const float most =
      static_cast<float>(255.0 * kCoarseDensityPx * kCoarseDensityPx * o.coarse_max_fine_share);
  // `coarse` keeps the seeds only: the validation's coarse agreement is for them alone.
  for (int y = 0; y < work.height; ++y) {
    float* c = coarse.ptr<float>(y);
    const uint16_t* n = sum.ptr<uint16_t>(y);
    float* d = disparity->ptr<float>(y);
    uint8_t* v = valid->ptr<uint8_t>(y);
    for (int x = 0; x < work.width; ++x) {
      if (!v[x] && std::isfinite(c[x]) && n[x] < most) {
        d[x] = c[x];
        v[x] = 255;
      } else {
        c[x] = std::numeric_limits<float>::quiet_NaN();
      }
    }
  }
  return coarse;
}

// The sub-pixel refinement by tile planes; the coarse level's seeds (`coarse`) get planes of their
// own. Returns the tile planes of the pixels matched at this size (empty without refinement).
TileGrid RefineWithSeeds(const DisparityOptions& o, const WorkArea& area, const cv::Mat& coarse,
                         cv::Mat* disparity, cv::Mat* valid) {
  TileGrid grid;
  if (!o.subpixel_refinement || o.refine_iterations <= 0) return grid;
  // The coarse level's seeds get planes of their own, so they do not pull the planes of the
  // surfaces matched at this size (which the growing step uses) at the edges where both meet.
  cv::Mat seeds_d, seeds_valid;
  // (The seeds that the edge check kept.)
  if (!coarse.empty()) seeds_valid = *valid & (coarse == coarse);
  const bool seeded = !seeds_valid.empty() && cv::countNonZero(seeds_valid) > 0;
  if (seeded) {
    valid->setTo(0, seeds_valid);
    seeds_d = disparity->clone();
  }
  grid = RefineByTilePlanes(o, area, disparity, valid);
  if (seeded) {
    RefineByTilePlanes(o, area, &seeds_d, &seeds_valid);
    seeds_d.copyTo(*disparity, seeds_valid);
    valid->setTo(255, seeds_valid);
  }
  return grid;
}

// Face pixels lost at depth edges: the valid region grown into pixels whose cross matches at
// their tile's plane nearest to their neighbours' mean (or that mean without planes).
void GrowOnTilePlanes(const DisparityOptions& o, const WorkArea& area, const TileGrid& grid,
                      const NoiseModel* noise, cv::Mat* disparity, cv::Mat* valid) {
  auto hypothesis = [&grid, &o](int x, int y, float neighbours) {
    if (grid.planes.empty()) return neighbours;
    float best = std::numeric_limits<float>::quiet_NaN();
    for (const TilePlane& plane : grid.At(x, y)) {
      if (!plane.ok) continue;
      const float d = static_cast<float>(plane.At(x, y));
      if (std::abs(d - neighbours) < o.plane_inlier_px &&
          !(std::abs(best - neighbours) <= std::abs(d - neighbours))) {
        best = d;
      }
    }
    return std::isfinite(best) ? best : neighbours;
  };
  GrowValid(o, area, noise, hypothesis, disparity, valid);
}

}  // namespace

cv::Range RowsRead(const DisparityOptions& o, const cv::Rect& roi, int image_rows) {
  const int reach = WorkMargin(o) + o.block_size_px / 2 + 1;
  cv::Range rows(std::max(0, roi.y - reach), std::min(image_rows, roi.br().y + reach));
  if (o.coarse_levels > 0) {  // the rows the coarse level reads, at full size
    const cv::Range coarse = RowsRead(CoarseOptions(o), HalfRect(roi), image_rows / 2);
    rows.start = std::min(rows.start, 2 * coarse.start);
    rows.end = std::max(rows.end, std::min(image_rows, 2 * coarse.end));
  }
  return rows;
}

void GradientSadOptions::Check() const {
  const char* kContext = "disparity: gradient_sad: ";
  Require(std::isfinite(min_texture_sobel_per_px) && min_texture_sobel_per_px >= 0, kContext,
          "min_texture_sobel_per_px must be >= 0");
  Require(std::isfinite(speckle_range_px) && speckle_range_px >= 0 && speckle_range_px <= 64,
          kContext, "speckle_range_px must be in [0, 64]");
}

void BlockMatchingOptions::Check() const {
  const char* kContext = "disparity: block_matching: ";
  Require(texture_threshold_sum >= 0, kContext, "texture_threshold_sum must be >= 0");
  Require(std::isfinite(speckle_range_px) && speckle_range_px >= 0 && speckle_range_px <= 64,
          kContext, "speckle_range_px must be in [0, 64]");
  Require(match_row_step == 1 || match_row_step == 2, kContext, "match_row_step must be 1 or 2");
}

void SemiGlobalOptions::Check() const {
  const char* kContext = "disparity: semi_global: ";
  Require(p1_per_block_px >= 0 && p2_per_block_px > p1_per_block_px && p2_per_block_px <= 1000,
          kContext, "p1_per_block_px must be >= 0 and below p2_per_block_px (<= 1000)");
  Require(speckle_range_px >= 0 && speckle_range_px <= 64, kContext,
          "speckle_range_px must be 0..64");
  Require(match_row_step == 1 || match_row_step == 2, kContext, "match_row_step must be 1 or 2");
}

int DisparityOptions::MatchRowStep() const {
  switch (matcher) {
    case Matcher::kBlockMatching:
      return block_matching.match_row_step;
    case Matcher::kSemiGlobal:
      return semi_global.match_row_step;
    case Matcher::kGradientSad:
      break;
  }
  return 1;
}

void DisparityOptions::Check() const {
  gradient_sad.Check();
  block_matching.Check();
  semi_global.Check();
  Require(block_size_px >= 5 && block_size_px <= 21 && block_size_px % 2 == 1, kDisparity,
          "block_size_px must be odd, 5..21");
  Require(uniqueness_ratio_percent >= 0 && uniqueness_ratio_percent <= 100, kDisparity,
          "uniqueness_ratio_percent must be 0..100");
  Require(speckle_window_px >= 0, kDisparity, "speckle_window_px must be >= 0");
  Require(left_right_max_diff_px >= 0 && left_right_max_diff_px <= 16, kDisparity,
          "left_right_max_diff_px must be 0..16");
  Require(refine_window_px >= 3 && refine_window_px % 2 == 1, kDisparity,
          "refine_window_px must be odd, >= 3");
  Require(tile_size_px >= 4 && tile_size_px <= 128, kDisparity, "tile_size_px must be 4..128");
  Require(plane_inlier_px > 0 && min_plane_pixels >= 3, kDisparity, "plane settings out of range");
  Require(refine_iterations >= 0 && refine_iterations <= 20, kDisparity,
          "refine_iterations must be 0..20");
  Require(min_zncc > -1 && min_zncc < 1, kDisparity, "min_zncc must be in (-1, 1)");
  Require(arm_relative_threshold > 0 && arm_min_threshold >= 0 && arm_max_length_px >= 1 &&
              arm_min_samples >= 3 && grow_iterations >= 0 && grow_iterations <= 255,
          kDisparity, "arm settings out of range");
  Require(grow_noise_min_samples >= 3, kDisparity, "grow_noise_min_samples must be >= 3");
  Require(min_window_stddev >= 0, kDisparity, "min_window_stddev must be >= 0");
  Require(std::isfinite(min_search_window_stddev_grey) && min_search_window_stddev_grey >= 0,
          kDisparity, "min_search_window_stddev_grey must be >= 0");
  Require(std::isfinite(min_search_window_mean_grey) && min_search_window_mean_grey >= 0 &&
              min_search_window_mean_grey < 255,
          kDisparity, "min_search_window_mean_grey must be in [0, 255)");
  Require(std::isfinite(refine_huber_grey) && refine_huber_grey > 0, kDisparity,
          "refine_huber_grey must be > 0");
  Require(std::isfinite(blend_agreement_px) && blend_agreement_px > 0, kDisparity,
          "blend_agreement_px must be > 0");
  Require(coarse_levels >= 0 && coarse_levels <= 3, kDisparity, "coarse_levels must be 0..3");
  Require(coarse_agreement_px > 0 && coarse_smoothness_px > 0, kDisparity,
          "coarse_agreement_px and coarse_smoothness_px must be > 0");
  Require(coarse_max_fine_share > 0 && coarse_max_fine_share <= 1, kDisparity,
          "coarse_max_fine_share must be in (0, 1]");
  Require(min_noise_signal_ratio >= 1 && max_noise_residual_ratio > 0, kDisparity,
          "min_noise_signal_ratio must be >= 1 and max_noise_residual_ratio > 0");
  completion.Check();
}

bool ComputeDisparity(const DisparityOptions& o, const cv::Mat& left, const cv::Mat& right,
                      const SearchWindow& window, DisparityMap* map, std::string* error) {
  o.Check();
  *error = InputProblem(left, right, window);
  if (!error->empty()) return false;
  std::ostringstream message;
  const cv::Rect image(0, 0, left.cols, left.rows);
  const cv::Rect roi = window.roi_px;
  auto start = SteadyClock::now();
  map->roi_px = roi;
  map->timings = StageTimings();

  // Only these rows of the images are read.
  const cv::Range rows = RowsRead(o, roi, left.rows);
  const cv::Rect band(0, rows.start, left.cols, rows.size());
  // Grey levels on the 8-bit scale: 16-bit input is scaled by its window's maximum.
  // (The left window's statistics and the right band's maximum side by side.)
  GreyStats window_stats, band_stats;
  SideBySide([&] { window_stats = Stats(left(roi)); }, [&] { band_stats = Stats(right(band)); });
  const double top = std::max(window_stats.max, band_stats.max);
  const double scale = EightBitScale(top);
  const double mean = window_stats.mean, stddev = window_stats.stddev;
  if (mean * scale < o.min_search_window_mean_grey) {
    message << "the search window is black (mean grey level " << mean * scale << " of 255)";
    *error = message.str();
    return false;
  }
  if (stddev * scale < o.min_search_window_stddev_grey) {
    message << "the search window is textureless (grey-level spread " << stddev * scale << ")";
    *error = message.str();
    return false;
  }

  // Block matching on a strip: the window's rows, and columns reaching left by the largest
  // disparity (the matcher leaves its first min + num disparities columns empty).
  const int r = o.block_size_px / 2;
  const int margin = WorkMargin(o);
  const int min_d = std::max(0, static_cast<int>(std::floor(window.min_disparity_px)) - 1);
  const int num_d =
      16 * ((static_cast<int>(std::ceil(window.max_disparity_px)) + 1 - min_d + 15) / 16);
  const cv::Rect work =
      cv::Rect(roi.x - margin, roi.y - margin, roi.width + 2 * margin, roi.height + 2 * margin) &
      image;
  const cv::Rect strip = cv::Rect(cv::Point(work.x - (min_d + num_d) - r - 1, work.y - r - 1),
                                  cv::Point(work.br().x + r + 1, work.br().y + r + 1)) &
                         image;
  map->timings.Add("prepare", MsSince(start));
  start = SteadyClock::now();
  const cv::Rect work_in_strip = work - strip.tl();
  cv::Mat disparity, valid;
  if (o.matcher == DisparityOptions::Matcher::kGradientSad) {
    // The exact range, with the pixel of slack at each end that a winner must not sit on.
    const int sad_num_d = static_cast<int>(std::ceil(window.max_disparity_px)) + 2 - min_d;
    MatchGradientSad(o, left(strip), right(strip), scale, min_d, sad_num_d, work_in_strip,
                     &disparity, &valid);
  } else {
    MatchWithOpenCv(o, left(strip), right(strip), scale, min_d, num_d, work_in_strip, &disparity,
                    &valid);
  }
  // The speckle filter (OpenCV's matchers have done their own), and outside the search range
  // (with a pixel's slack) is invalid.
  CleanMatches(o, o.matcher == DisparityOptions::Matcher::kGradientSad,
               static_cast<float>(window.min_disparity_px - 1.0),
               static_cast<float>(window.max_disparity_px + 1.0), &disparity, &valid);
  map->timings.Add("match", MsSince(start));

  // Coarse to fine: the pixels left invalid take the coarse level's disparity, if it has one
  // (checked for fattening at this size with the rest below).
  start = SteadyClock::now();
  const cv::Mat coarse = SeedFromCoarseLevel(o, left, right, window, work, &disparity, &valid);
  map->timings.Add("coarse", MsSince(start));

  start = SteadyClock::now();
  // The work area's rows of the right image; work is in those rows' coordinates.
  WorkArea area;
  area.work = work - band.tl();
  if (scale == 1.0) {  // 8-bit grey levels already: views, not copies
    area.left = left(work);
    area.right = right(band);
  } else {
    left(work).convertTo(area.left, CV_32F, scale);
    right(band).convertTo(area.right, CV_32F, scale);
  }
  RemoveFattening(o, area, disparity, &valid);
  map->timings.Add("edges", MsSince(start));

  start = SteadyClock::now();
  const TileGrid grid = RefineWithSeeds(o, area, coarse, &disparity, &valid);
  map->timings.Add("refine", MsSince(start));

  // Face pixels lost at depth edges: tried at their tile's plane nearest to their neighbours.
  start = SteadyClock::now();
  // (The noise, for the growing step's faint crosses and the validation.)
  const NoiseModel noise =
      o.noise_consistent_validation || o.grow_noise_consistent || o.completion.enabled
          ? EstimateNoise(area.left)
          : NoiseModel();
  GrowOnTilePlanes(o, area, grid, o.grow_noise_consistent ? &noise : nullptr, &disparity, &valid);
  map->timings.Add("grow", MsSince(start));

  // Keep the pixels whose window matches: ZNCC over the valid pixels of the window.
  start = SteadyClock::now();
  const cv::Rect roi_in_work = roi - work.tl();
  Validate(o, area, disparity, roi_in_work, noise, coarse, &valid, map);
  map->timings.Add("validate", MsSince(start));

  // Unmeasured pixels on the planes of their segments' measurements.
  if (o.completion.enabled) {
    start = SteadyClock::now();
    CompleteBySegmentPlanes(o.completion, area.left, roi_in_work.tl(),
                            area.right.rowRange(area.work.y, area.work.y + area.work.height),
                            area.work.x, noise, &map->disparity_px, &map->valid, &map->completed);
    map->timings.Add("complete", MsSince(start));
  }
  return true;
}

}  // namespace pallet
