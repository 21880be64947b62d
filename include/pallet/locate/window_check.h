#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/envelope.h"
#include "pallet/core/status.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/search_window.h"

namespace pallet {

// Whether a frame can tell that no pallet is there (issue 16). `no_pallet` tells the truck that
// the slot is empty; it is only said when the depth stage measured the search window well enough
// and what it measured is no pallet face. The check samples blocks on a grid over the window and
// matches each textured one in the right image over a wide range of disparities (negative ones
// too) and a few rows up and down, so it sees what the depth stage, which searches only the
// window's disparities on its own row, cannot: images swapped or the same, a vertical offset
// between them, a right camera that sees nothing of what the left one sees, and surfaces nearer
// or farther than the window's depths (a back wall seen through an empty slot is a measurement).
struct WindowCheckOptions {
  bool enabled = true;
  // Detection (the face plane and the template, not the pose refinement) also uses the blocks
  // that the depth stage left invalid but that match confidently, by the test below, within the
  // window's disparities: a faint or grain-along-the-row texture the depth stage's checks reject
  // is still evidence of a surface there (issue 15). Their disparity fills the block's pixels.
  bool detection_uses_block_matches = true;
  // Blocks of block_px x block_px on a grid over the window (at least block_px apart, at most
  // max_map_samples of them) make the map of what was measured; fault_samples of the textured
  // ones, spread over the window, are searched for the faults.
  int block_px = 15;
  int max_map_samples = 400;
  int fault_samples = 48;
  // A block is textured when its standard deviation is at least this (grey levels, 8-bit scale).
  double min_block_stddev_grey = 2.0;
  // The wide search: disparities up to D = max(min_search_disparity_px, 2 x the window's
  // largest); the fault search also from -D and within +-search_rows_px rows (a row offset is
  // measured up to one row less).
  double min_search_disparity_px = 64.0;
  int search_rows_px = 5;
  // A match is confident when its ZNCC is at least min_match_zncc and its cost (1 - ZNCC) at
  // most max_cost_ratio times that of any match more than 2 px away from it. A faint texture
  // under the cameras' noise matches its true place at a ZNCC of s^2 / (s^2 + noise^2) only
  // (0.75 for a texture of 2.5 grey levels under noise of 1.4), while the best of the search's
  // thousands of chance positions of a 15 x 15 block reaches about 0.25 (4 standard deviations
  // of 1/15); a grain along the rows matches well a few pixels beside its place too, so the
  // runner-up is judged by its cost's ratio, not by a fixed margin.
  double min_match_zncc = 0.5;
  double max_cost_ratio = 0.6;
  // A block counts as measured by the depth stage when at least this share of its pixels has a
  // valid disparity.
  double min_block_valid_share = 0.5;
  // no_pallet needs, wherever the envelope may put the face (offsets on a grid of
  // placement_step_mm), at least min_measured_share of the blocks on its solid parts (boards and
  // blocks, not the pockets) measured: by the depth stage, or by a confident match at a depth
  // outside the window's (the background seen through an empty slot). A face whose boards and
  // blocks went unmeasured cannot pass as an empty slot, however well its pockets' background
  // was seen.
  double placement_step_mm = 10.0;
  double min_measured_share = 0.5;
  // A placement whose pockets have no edges in the left image also counts its blocks without
  // texture as measured: a face there, painted or dim, would show the steps between its boards
  // and blocks and its pockets' voids. Of each pocket its top, bottom and inner side edge are
  // looked for (the outer one is where a neighbour's silhouette or an upright often stands).
  // An edge's step: the mean across it (3 rows or columns on either side) over the middle
  // pocket_edge_span_share of its length, in four pieces each of which must show it, at its
  // largest within the placement's rounding (half of placement_step_mm) plus
  // pocket_edge_slack_px, less the largest such step on its continuation beyond the pocket's
  // corners on the face (where a beam's edge runs on, and where the surface's texture shows what
  // its own steps are). The edge is there when that is at least min_pocket_edge_step_grey
  // (8-bit scale), or in a dim window min_pocket_edge_step_share_of_mean of its mean grey if
  // that is less: a dim face's edges are as faint as its grey levels.
  // A placement is ruled out by its edges when at most max_pocket_edges_seen of the six are
  // there. The localizer looks at the edges only when the detection found no plane for the face
  // (a plane it turned down, a face hidden in part by a cable say, is something face-like).
  bool use_pocket_edges = true;
  double min_pocket_edge_step_grey = 2.0;
  double min_pocket_edge_step_share_of_mean = 0.05;
  int pocket_edge_slack_px = 3;
  double pocket_edge_span_share = 0.6;
  int max_pocket_edges_seen = 1;
  // Faults are judged on at least min_fault_matches confident matches (or textured blocks) of
  // the fault search: a median row offset of max_row_offset_px or more is a misaligned rig; a
  // share of max_negative_share or more at negative disparities, swapped images; a share of
  // min_identical_share or more that match at exactly zero shift with a ZNCC of
  // identical_zncc, the same image twice; less than min_matched_share of the textured blocks
  // matched at all, a right image that does not show the left one's scene.
  int min_fault_matches = 8;
  double max_row_offset_px = 0.35;
  double max_negative_share = 0.5;
  double identical_zncc = 0.995;
  double min_identical_share = 0.8;
  double min_matched_share = 0.2;
  // A window this flat (standard deviation, grey levels, 8-bit scale) in either image is blank
  // (a dead, covered or black camera).
  double min_window_stddev_grey = 1.0;
  void Check() const;  // throws std::invalid_argument
};

// What the check saw, counted in sample blocks.
struct WindowCheckResult {
  bool ran = false;
  int samples = 0;          // blocks of the map
  int textured = 0;         // textured left blocks
  int dense_valid = 0;      // blocks the depth stage measured
  int matched_nearer = 0;   // confidently matched at a larger disparity than the window's
  int matched_farther = 0;  // ... at a smaller one
  int lost_in_range = 0;    // ... within the window's, but not measured by the depth stage
  // The disparities of the blocks matched outside the window's range (farther or nearer).
  std::vector<float> outside_disparities_px;
  // The fault search: blocks searched, confident matches, of them at negative disparities, and
  // blocks that match at exactly zero shift.
  int fault_searched = 0;
  int fault_matched = 0;
  int fault_negative = 0;
  int identical = 0;
  // The worst placement's share of measured blocks on the face's solid parts, and of blocks
  // there without texture.
  double measured_share = 0.0;
  double textureless_share = 0.0;
  // Of the worst placement: how many of its pockets' six edges the left image shows (-1 when
  // the edges were not looked at), and whether its blocks without texture counted as measured
  // for want of them.
  int pocket_edges_seen = -1;
  bool ruled_out_by_edges = false;
  double row_offset_px = 0.0;  // median of the fault search's row offsets (right - left)
  double right_stddev_grey = 0.0;
  double right_mean_grey = 0.0;
  // Empty when the frame can tell; otherwise kBadInput (the cameras or the rig) or
  // kLowConfidence (the scene), with the reason.
  std::optional<Status> verdict;
  std::string reason;
};

// The depth stage's disparity over the window with its invalid blocks (a grid of block_px
// blocks) filled where the block matches confidently within the window's disparity range: the
// detection's evidence. `rescued`, when given, counts the blocks filled.
cv::Mat BlockMatchedDisparity(const WindowCheckOptions& options, const cv::Mat& left,
                              const cv::Mat& right, cv::Range rows, double grey_to_8bit,
                              const SearchWindow& window, const cv::Mat& disparity_px,
                              int* rescued = nullptr);

// Checks a frame whose depth stage found no pallet face. `left` and `right` are the rectified
// grey images (CV_32F, `rows` filled), `grey_to_8bit` the factor from their units to the 8-bit
// scale, `disparity_px` the depth stage's disparity over window.roi_px (NaN invalid); the face,
// the envelope, the rectified camera's focal lengths and principal point (pixels) and the expected
// face centre place the window's core.
WindowCheckResult CheckWindow(const WindowCheckOptions& options, const cv::Mat& left,
                              const cv::Mat& right, cv::Range rows, double grey_to_8bit,
                              const SearchWindow& window, const cv::Mat& disparity_px,
                              const PalletFace& face, const EnvelopeOptions& envelope,
                              const Eigen::Vector2d& focal_px, const Eigen::Vector2d& centre_px,
                              const Eigen::Vector3d& expected_face_center_m);

}  // namespace pallet
