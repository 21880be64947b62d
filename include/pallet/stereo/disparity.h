#pragma once

#include <opencv2/core.hpp>

#include "pallet/core/status.h"
#include "pallet/stereo/search_window.h"
#include "pallet/stereo/segment_completion.h"

namespace pallet {

// The settings of one matcher whose meaning is that matcher's own (the texture measure, the
// speckle filter's units, the row step): DisparityOptions holds one struct per matcher and uses
// the one its `matcher` names.
//
// kGradientSad: sums of absolute differences of x gradients (StereoBM's prefilter) over the
// block.
struct GradientSadOptions {
  // The block's mean prefiltered |x gradient| (the 3x3 Sobel response: 8 per grey level per
  // pixel, clamped at 31) below which it has too little texture to match: 2 is 0.25 grey levels
  // per pixel.
  double min_texture_sobel_per_px = 2.0;
  // The speckle filter's range (DisparityOptions::speckle_window_px), compared in 1/16 px as
  // StereoBM's and cv::filterSpeckles do: 1/16 px also removes slanted surfaces such as the
  // pockets' side walls, which would otherwise pull the face's tile planes at the pockets' edges.
  double speckle_range_px = 1.0 / 16.0;

  void Check() const;  // throws std::invalid_argument
};

// kBlockMatching: OpenCV's StereoBM.
struct BlockMatchingOptions {
  // StereoBM's textureThreshold: the block's sum of prefiltered |x gradient| below which it is
  // not matched.
  int texture_threshold_sum = 2;
  // StereoBM's speckle range, in 1/16 px as StereoBM compares it.
  double speckle_range_px = 1.0 / 16.0;
  // Match every n-th row (1 or 2); the rows between take the mean of their neighbours where
  // those agree. The refinement and the checks after it work on every row. 2 halves StereoBM's
  // matching time but lets more of the face's disparity into the pockets (docs/RESULTS.md).
  int match_row_step = 1;

  void Check() const;  // throws std::invalid_argument
};

// kSemiGlobal: OpenCV's StereoSGBM (3-way).
struct SemiGlobalOptions {
  // The smoothness penalties P1 and P2, per pixel of the block (P1 = this times block_size_px
  // squared; OpenCV's documented choice is 8 and 32 per channel).
  int p1_per_block_px = 8;
  int p2_per_block_px = 32;
  // StereoSGBM's speckle range, in whole pixels (it multiplies by 16 itself).
  int speckle_range_px = 1;
  // As BlockMatchingOptions::match_row_step.
  int match_row_step = 1;

  void Check() const;  // throws std::invalid_argument
};

// Block matching on the search window, then a sub-pixel refinement that is not pixel-locked:
// the window is cut into tiles, and in each tile a disparity plane (one or two, where a depth
// edge crosses it) is fitted to the block-matching result and then refined by photometric
// Gauss-Newton alignment of the right image to the left (with a gain and an offset between the
// cameras), so fractional disparities carry no bias toward integers. Pixels near the border of
// the valid region are checked on a support region that stops at intensity edges, so pocket
// voids are not filled with the face's disparity by window fattening, and face pixels lost at
// depth edges are recovered.
struct DisparityOptions {
  // kGradientSad (the default): sums of absolute differences of x gradients (StereoBM's
  // prefilter) over the block, for the search window's disparity range only (StereoBM's must be
  // a multiple of 16), winner takes all with the uniqueness, texture and left-right settings
  // below, a parabola for the sub-pixel value, then the speckle filter; vectorised (AVX2 where
  // the processor has it) and run in row bands side by side. kBlockMatching / kSemiGlobal:
  // OpenCV's StereoBM / StereoSGBM (3-way), run in two row bands side by side, with the same
  // settings. docs/RESULTS.md compares them.
  enum class Matcher { kGradientSad, kBlockMatching, kSemiGlobal } matcher = Matcher::kGradientSad;
  // Each matcher's own settings (the one `matcher` names is used).
  GradientSadOptions gradient_sad;
  BlockMatchingOptions block_matching;
  SemiGlobalOptions semi_global;
  int block_size_px = 9;
  int uniqueness_ratio_percent = 10;
  // Speckle filter: connected regions of at most speckle_window_px pixels whose neighbours
  // differ by at most the matcher's speckle range are removed (0: no filter).
  int speckle_window_px = 150;
  // Left-right check: a match is kept when the right image's best match back lands within this
  // many pixels of it (whole pixels; the OpenCV matchers' disp12MaxDiff).
  int left_right_max_diff_px = 1;
  // Sub-pixel refinement by tile planes. A pixel joins a plane when its block-matching disparity
  // is within plane_inlier_px of it; a second plane is fitted where at least
  // min_plane_pixels pixels are left over.
  bool subpixel_refinement = true;
  int tile_size_px = 32;
  int refine_iterations = 1;
  double plane_inlier_px = 1.0;
  int min_plane_pixels = 24;
  // Validation: a pixel is kept when the ZNCC over the valid pixels of the refine_window_px
  // window around it, at its refined disparity, is at least min_zncc.
  int refine_window_px = 9;
  double min_zncc = 0.85;
  // A pixel below min_zncc is kept where the two images agree within the noise, which the depth
  // stage estimates on the left image per grey level: the residual variance between the left
  // window and the warped right one at most max_noise_residual_ratio times the pair's noise
  // variance, and each window's variance at least min_noise_signal_ratio times its noise
  // variance. Low contrast lowers ZNCC (signal / (signal + noise)) without making a match wrong;
  // a flat void (no variance beyond its noise) is not kept. Off: ZNCC alone.
  bool noise_consistent_validation = true;
  double max_noise_residual_ratio = 1.5;
  double min_noise_signal_ratio = 1.6;
  // Edge-aware check near the borders of the valid region: each pixel's support (a cross of
  // arms) stops where the grey value differs from the centre's by more than
  // max(arm_min_threshold, arm_relative_threshold * centre) (grey levels on the 8-bit scale), or
  // at arm_max_length_px; the pixel is kept when the cross matches at its disparity with a ZNCC
  // of at least min_zncc over at least arm_min_samples pixels. Invalid pixels next to valid
  // ones are tried with their neighbours' disparity, up to grow_iterations rings (at most 255).
  double arm_relative_threshold = 0.3;
  double arm_min_threshold = 6.0;
  int arm_max_length_px = 8;
  int arm_min_samples = 9;
  int grow_iterations = 5;
  // The growing step also takes a cross of at least grow_noise_min_samples samples whose two
  // sides agree within the image noise (as the validation below judges a window): a faint
  // texture's ZNCC stays low although the match is right. The check near the borders keeps ZNCC
  // alone: with the noise test there it kept pixels at the pockets' edges that raised the
  // nominal disparity RMS above 0.1 px (docs/RESULTS.md).
  bool grow_noise_consistent = true;
  int grow_noise_min_samples = 25;
  // Coarse to fine: the whole stage is run on images of half the size (recursively,
  // coarse_levels times), where the noise is halved and a block covers four times the area; a
  // pixel the full-size matching left invalid (faint or low-contrast texture) takes twice the
  // coarse disparity, is refined with the others by the tile planes, and is kept when its
  // refined disparity stays within coarse_agreement_px of that (the coarse level validated it
  // on its own, larger windows) or when it passes the validation above.
  // A coarse pixel is used only where its 3 x 3 coarse neighbours are valid and within
  // coarse_smoothness_px of each other (full-size pixels): coarse blocks blur depth edges; and
  // only where the full-size matching left valid less than coarse_max_fine_share of the 15 x 15
  // pixels around: a surface matched at full size keeps its own disparities up to its edges.
  int coarse_levels = 1;
  double coarse_agreement_px = 1.0;
  double coarse_smoothness_px = 0.5;
  double coarse_max_fine_share = 0.3;
  // The grey-level spread (8-bit scale) below which a matching window counts as textureless.
  double min_window_stddev = 1.5;
  // The grey-level spread (8-bit scale) of the whole search window below which the frame is
  // bad input (textureless: a uniform image, a lens cap). The darkest frames of the appearance
  // bench with a pallet in view (mean grey 5) have about 2.8, and their outline is found.
  double min_search_window_stddev_grey = 1.5;
  // A search window whose mean grey level (8-bit scale) is below this is black: bad input, the
  // depth stage does not run. (The localizer's exposure check, LocalizerOptions::min_mean_grey,
  // calls a window up to 16 underexposed; between the two the depth stage still runs, so a dim
  // face's outline can be found.)
  double min_search_window_mean_grey = 2.0;
  // The tile planes' photometric fit weighs a residual beyond this many grey levels (8-bit
  // scale) down (Huber): a glint or an occluding edge inside a tile does not pull its plane.
  double refine_huber_grey = 6.0;
  // A pixel's disparity is blended over the planes of the four tiles around it that agree with
  // its own within this (planes across a depth edge stay apart).
  double blend_agreement_px = 0.3;
  // The last step, where enabled (it is not by default): unmeasured pixels of segments whose
  // measured pixels lie on a plane take that plane's disparity where the images agree
  // (segment_completion.h).
  SegmentCompletionOptions completion;

  // The rows the matcher matches: every one, or every match_row_step-th of an OpenCV matcher.
  int MatchRowStep() const;

  void Check() const;  // throws std::invalid_argument
};

// A disparity map on the search window: disparity_px is CV_32F of roi size, NaN where invalid.
struct DisparityMap {
  cv::Rect roi_px;
  cv::Mat disparity_px;
  cv::Mat valid;  // CV_8U, 255 where valid
  // CV_8U, 255 where the disparity is its segment's plane (SegmentCompletionOptions) rather than
  // a match of the pixel's own; such pixels are valid too. Empty where completion is off.
  cv::Mat completed;
  StageTimings timings;
};

// `left` and `right` are the rectified images (CV_32F grey, full size); only the rows
// RowsRead() gives are read, so a caller may fill just those. Returns false with a sentence in
// `*error` for input it cannot use (sizes, an empty, black or textureless window).
// The rows of the images that ComputeDisparity reads for a search window.
cv::Range RowsRead(const DisparityOptions& options, const cv::Rect& roi, int image_rows);

bool ComputeDisparity(const DisparityOptions& options, const cv::Mat& left, const cv::Mat& right,
                      const SearchWindow& window, DisparityMap* map, std::string* error);

}  // namespace pallet
