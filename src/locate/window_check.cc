// Whether a frame without a pallet face can say that the slot is empty: blocks of the window
// matched over a wide range of disparities (and, for the faults, rows), against the depth
// stage's own measurements.
#include "pallet/locate/window_check.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/require.h"
#include "locate_internal.h"
#include "pocket_edge_probe.h"

namespace pallet {
namespace {

bool Share(double v) { return std::isfinite(v) && v >= 0 && v <= 1; }

struct Sample {
  cv::Point centre;
  bool textured = false;
  bool dense = false;
  bool matched = false;  // by the map's search along the row
  double disparity_px = 0.0;
};

// The best match of a left block in the right image within a range of disparities and rows.
struct Match {
  bool confident = false;
  bool row_sharp = false;  // the row peak is sharp enough to give a row offset
  bool identical = false;  // at exactly zero shift with options.identical_zncc
  double disparity_px = 0.0;
  double row_offset_px = 0.0;
};

Match MatchBlock(const WindowCheckOptions& o, const cv::Mat& left, const cv::Mat& right,
                 const cv::Rect& block, int min_d, int max_d, int rows_pm, cv::Mat* scores) {
  Match m;
  const int x0 = std::max(0, block.x - max_d);
  const int x1 = std::min(right.cols, block.x + block.width - min_d);
  const int y0 = block.y - rows_pm, y1 = block.y + block.height + rows_pm;
  if (x1 - x0 < block.width + 4) return m;
  cv::matchTemplate(right(cv::Rect(x0, y0, x1 - x0, y1 - y0)), left(block), *scores,
                    cv::TM_CCOEFF_NORMED);
  const cv::Mat& z = *scores;
  double best = -2.0;
  cv::Point at;
  for (int y = 0; y < z.rows; ++y) {
    const float* row = z.ptr<float>(y);
    for (int x = 0; x < z.cols; ++x) {
      if (std::isfinite(row[x]) && row[x] > best) {
        best = row[x];
        at = {x, y};
      }
    }
  }
  double second = -2.0;
  for (int y = 0; y < z.rows; ++y) {
    const float* row = z.ptr<float>(y);
    for (int x = 0; x < z.cols; ++x) {
      if (std::abs(x - at.x) > 2 && std::isfinite(row[x])) {
        second = std::max<double>(second, row[x]);
      }
    }
  }
  m.identical = at == cv::Point(block.x - x0, rows_pm) && best >= o.identical_zncc;
  if (best < o.min_match_zncc || 1.0 - best > o.max_cost_ratio * (1.0 - second)) return m;
  m.confident = true;
  double du = 0.0, dv = 0.0;
  if (at.x > 0 && at.x + 1 < z.cols) {
    du = locate::ParabolaPeakOffset(z.at<float>(at.y, at.x - 1), best, z.at<float>(at.y, at.x + 1));
  }
  if (at.y > 0 && at.y + 1 < z.rows) {
    const double above = z.at<float>(at.y - 1, at.x), below = z.at<float>(at.y + 1, at.x);
    dv = locate::ParabolaPeakOffset(above, best, below);
    // A texture that runs along the rows says nothing about them.
    m.row_sharp = best - std::max(above, below) >= 0.01;
  }
  m.disparity_px = block.x - (x0 + at.x + du);
  m.row_offset_px = (y0 + at.y + dv) - block.y;
  return m;
}

std::string Percent(double share) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(0);
  s << share * 100.0 << "%";
  return s.str();
}

}  // namespace

void WindowCheckOptions::Check() const {
  Require(block_px >= 5 && block_px <= 41 && block_px % 2 == 1,
          "window_check: block_px must be odd and in [5, 41]");
  Require(max_map_samples >= 4 && max_map_samples <= 10000 && fault_samples >= 1 &&
              fault_samples <= 1000,
          "window_check: max_map_samples must be in [4, 10000], fault_samples in [1, 1000]");
  Require(std::isfinite(placement_step_mm) && placement_step_mm >= 1,
          "window_check: placement_step_mm must be at least 1");
  Require(std::isfinite(min_block_stddev_grey) && min_block_stddev_grey >= 0,
          "window_check: min_block_stddev_grey must not be negative");
  Require(std::isfinite(min_search_disparity_px) && min_search_disparity_px >= 1 &&
              min_search_disparity_px <= 1024,
          "window_check: min_search_disparity_px must be in [1, 1024]");
  Require(search_rows_px >= 1 && search_rows_px <= 16,
          "window_check: search_rows_px must be in [1, 16]");
  Require(std::isfinite(min_match_zncc) && min_match_zncc > 0 && min_match_zncc <= 1,
          "window_check: min_match_zncc must be in (0, 1]");
  Require(std::isfinite(max_cost_ratio) && max_cost_ratio > 0 && max_cost_ratio <= 1,
          "window_check: max_cost_ratio must be in (0, 1]");
  Require(Share(min_block_valid_share) && Share(min_measured_share) && Share(max_negative_share) &&
              Share(min_identical_share) && Share(min_matched_share) && Share(identical_zncc),
          "window_check: shares and ZNCC levels must be in [0, 1]");
  Require(min_fault_matches >= 1, "window_check: min_fault_matches must be at least 1");
  Require(std::isfinite(max_row_offset_px) && max_row_offset_px > 0 &&
              max_row_offset_px < search_rows_px,
          "window_check: max_row_offset_px must be positive and below search_rows_px");
  Require(std::isfinite(min_window_stddev_grey) && min_window_stddev_grey >= 0,
          "window_check: min_window_stddev_grey must not be negative");
  Require(std::isfinite(min_pocket_edge_step_grey) && min_pocket_edge_step_grey > 0 &&
              std::isfinite(min_pocket_edge_step_share_of_mean) &&
              min_pocket_edge_step_share_of_mean > 0,
          "window_check: min_pocket_edge_step_grey and min_pocket_edge_step_share_of_mean must "
          "be positive");
  Require(pocket_edge_slack_px >= 0 && pocket_edge_slack_px <= 50,
          "window_check: pocket_edge_slack_px must be in [0, 50]");
  Require(std::isfinite(pocket_edge_span_share) && pocket_edge_span_share > 0 &&
              pocket_edge_span_share <= 1,
          "window_check: pocket_edge_span_share must be in (0, 1]");
  Require(max_pocket_edges_seen >= 0 && max_pocket_edges_seen < 6,
          "window_check: max_pocket_edges_seen must be in [0, 5]");
}

cv::Mat BlockMatchedDisparity(const WindowCheckOptions& o, const cv::Mat& left,
                              const cv::Mat& right, cv::Range rows, double grey_to_8bit,
                              const SearchWindow& window, const cv::Mat& disparity_px,
                              int* rescued) {
  cv::Mat filled = disparity_px.clone();
  if (rescued) *rescued = 0;
  const cv::Rect roi = window.roi_px;
  if (roi.area() <= 0 || disparity_px.size() != roi.size() || left.type() != CV_32F ||
      right.type() != CV_32F) {
    return filled;
  }
  const int half = o.block_px / 2;
  const int min_d = static_cast<int>(std::floor(window.min_disparity_px)) - 1;
  const int max_d = static_cast<int>(std::ceil(window.max_disparity_px)) + 1;
  std::vector<cv::Point> centres;
  for (int v = roi.y + half; v + half < roi.y + roi.height; v += o.block_px) {
    if (v - half < rows.start || v + half >= rows.end) continue;
    for (int u = roi.x + half; u + half < roi.x + roi.width; u += o.block_px)
      centres.push_back({u, v});
  }
  std::vector<int> counts(centres.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(centres.size())), [&](const cv::Range& range) {
    cv::Mat scores;
    for (int i = range.start; i < range.end; ++i) {
      const cv::Rect block(centres[i].x - half, centres[i].y - half, o.block_px, o.block_px);
      cv::Mat d = filled(block - roi.tl());
      int valid = 0;
      for (int y = 0; y < d.rows; ++y) {
        const float* row = d.ptr<float>(y);
        for (int x = 0; x < d.cols; ++x) valid += std::isfinite(row[x]) ? 1 : 0;
      }
      if (valid >= o.min_block_valid_share * block.area()) continue;
      cv::Scalar mean, stddev;
      cv::meanStdDev(left(block), mean, stddev);
      if (stddev[0] * grey_to_8bit < o.min_block_stddev_grey) continue;
      const Match m = MatchBlock(o, left, right, block, min_d, max_d, 0, &scores);
      if (!m.confident || m.disparity_px < window.min_disparity_px ||
          m.disparity_px > window.max_disparity_px) {
        continue;
      }
      // The block's own valid pixels keep their disparity; the others take the block's.
      for (int y = 0; y < d.rows; ++y) {
        float* row = d.ptr<float>(y);
        for (int x = 0; x < d.cols; ++x) {
          if (!std::isfinite(row[x])) row[x] = static_cast<float>(m.disparity_px);
        }
      }
      counts[i] = 1;
    }
  });
  if (rescued) {
    for (int c : counts) *rescued += c;
  }
  return filled;
}

namespace {

// The map's grid: blocks inside the window whose rows (with the row search) have been read, each
// dense where the depth stage measured it, textured, and where neither dense nor flat matched
// along the row (from the far background up to a quarter nearer than the window's nearest
// depth).
std::vector<Sample> MapSamples(const WindowCheckOptions& o, const cv::Mat& left,
                               const cv::Mat& right, cv::Range rows, double grey_to_8bit,
                               const SearchWindow& window, const cv::Mat& disparity_px) {
  const cv::Rect roi = window.roi_px;
  const int half = o.block_px / 2;
  const int step = std::max(
      o.block_px,
      static_cast<int>(std::ceil(std::sqrt(static_cast<double>(roi.area()) / o.max_map_samples))));
  std::vector<Sample> samples;
  for (int v = roi.y + half; v + half < roi.y + roi.height; v += step) {
    if (v - half - o.search_rows_px < rows.start || v + half + o.search_rows_px >= rows.end) {
      continue;
    }
    for (int u = roi.x + half; u + half < roi.x + roi.width; u += step) {
      Sample s;
      s.centre = {u, v};
      samples.push_back(s);
    }
  }
  const int map_max_d = static_cast<int>(std::ceil(1.25 * window.max_disparity_px)) + 2;
  cv::parallel_for_(cv::Range(0, static_cast<int>(samples.size())), [&](const cv::Range& range) {
    cv::Mat scores;
    for (int i = range.start; i < range.end; ++i) {
      Sample& s = samples[i];
      const cv::Rect block(s.centre.x - half, s.centre.y - half, o.block_px, o.block_px);
      const cv::Mat d = disparity_px(block - roi.tl());
      int valid = 0;
      for (int y = 0; y < d.rows; ++y) {
        const float* row = d.ptr<float>(y);
        for (int x = 0; x < d.cols; ++x) valid += std::isfinite(row[x]) ? 1 : 0;
      }
      s.dense = valid >= o.min_block_valid_share * block.area();
      cv::Scalar block_mean, block_stddev;
      cv::meanStdDev(left(block), block_mean, block_stddev);
      s.textured = block_stddev[0] * grey_to_8bit >= o.min_block_stddev_grey;
      if (s.dense || !s.textured) continue;
      const Match m = MatchBlock(o, left, right, block, -2, map_max_d, 0, &scores);
      s.matched = m.confident;
      s.disparity_px = m.disparity_px;
    }
  });
  return samples;
}

// The faults: textured blocks spread over the window, searched in two dimensions on images of
// half the size (the rows read, halved: a quarter of the work per block, half the range), the
// block a little larger than half the map's (9 px for 15) so that its chance matches stay low.
// Fills r's fault counts and row offset; returns the row offsets of the sharp matches.
std::vector<double> SearchFaults(const WindowCheckOptions& o, const cv::Mat& left,
                                 const cv::Mat& right, cv::Range rows, int max_d,
                                 const std::vector<Sample>& samples, WindowCheckResult* r) {
  std::vector<int> textured;
  for (int i = 0; i < r->samples; ++i) {
    if (samples[i].textured) textured.push_back(i);
  }
  r->textured = static_cast<int>(textured.size());
  const int searched = std::min<int>(o.fault_samples, r->textured);
  const cv::Rect band(0, rows.start, left.cols, rows.size());
  cv::Mat left_half, right_half;
  cv::pyrDown(left(band), left_half);
  cv::pyrDown(right(band), right_half);
  int half_block = o.block_px / 2 + 2;
  if (half_block % 2 == 0) ++half_block;
  const int half_rows = (o.search_rows_px + 1) / 2, half_d = (max_d + 1) / 2;
  std::vector<Match> faults(searched);
  const int n_textured = r->textured;
  cv::parallel_for_(cv::Range(0, searched), [&](const cv::Range& range) {
    cv::Mat scores;
    for (int k = range.start; k < range.end; ++k) {
      const Sample& s = samples[textured[static_cast<size_t>(k) * n_textured / searched]];
      const cv::Rect block(s.centre.x / 2 - half_block / 2,
                           (s.centre.y - rows.start) / 2 - half_block / 2, half_block, half_block);
      if (block.x < 0 || block.x + block.width > left_half.cols || block.y - half_rows < 0 ||
          block.y + block.height + half_rows > left_half.rows) {
        continue;
      }
      Match m = MatchBlock(o, left_half, right_half, block, -half_d, half_d, half_rows, &scores);
      m.disparity_px *= 2.0;
      m.row_offset_px *= 2.0;
      faults[k] = m;
    }
  });
  r->fault_searched = searched;
  std::vector<double> offsets;
  for (const Match& m : faults) {
    r->identical += m.identical ? 1 : 0;
    if (!m.confident) continue;
    ++r->fault_matched;
    r->fault_negative += m.disparity_px < -0.5 ? 1 : 0;
    if (m.row_sharp) offsets.push_back(m.row_offset_px);
  }
  if (!offsets.empty()) {
    std::vector<double> sorted = offsets;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    r->row_offset_px = sorted[sorted.size() / 2];
  }
  return offsets;
}

// Which samples were measured: by the depth stage, or matched at a depth outside the window's
// (counted in r).
std::vector<uint8_t> MeasuredSamples(const std::vector<Sample>& samples, const SearchWindow& window,
                                     WindowCheckResult* r) {
  std::vector<uint8_t> measured(samples.size(), 0);
  for (size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    r->dense_valid += s.dense ? 1 : 0;
    if (s.dense) {
      measured[i] = 1;
    } else if (s.matched) {
      if (s.disparity_px < window.min_disparity_px - 1.0) {
        ++r->matched_farther;
        r->outside_disparities_px.push_back(static_cast<float>(s.disparity_px));
        measured[i] = 1;
      } else if (s.disparity_px > window.max_disparity_px + 1.0) {
        ++r->matched_nearer;
        r->outside_disparities_px.push_back(static_cast<float>(s.disparity_px));
        measured[i] = 1;
      } else {
        ++r->lost_in_range;
      }
    }
  }
  return measured;
}

// The worst placement of the face within the envelope: the share of the blocks on its solid parts
// that were measured (into r). False when no placement holds a sample.
bool WorstPlacement(const WindowCheckOptions& o, const std::vector<Sample>& samples,
                    const std::vector<uint8_t>& measured, const locate::PocketEdgeProbe& edges,
                    const PalletFace& face, const EnvelopeOptions& envelope,
                    const Eigen::Vector2d& focal_px, const Eigen::Vector2d& centre_px,
                    const Eigen::Vector3d& expected, WindowCheckResult* r) {
  const double z = expected.z();
  const double lateral = envelope.MaxLateralMm() / 1000.0;
  const double vertical = envelope.MaxVerticalMm() / 1000.0;
  const double place_step = o.placement_step_mm / 1000.0;
  bool any_placement = false;
  for (double dy = -vertical; dy <= vertical + 1e-9; dy += place_step) {
    for (double dx = -lateral; dx <= lateral + 1e-9; dx += place_step) {
      int on_solid = 0, solid_measured = 0, solid_textureless = 0;
      for (size_t i = 0; i < samples.size(); ++i) {
        const cv::Point c = samples[i].centre;
        const double x = (c.x - centre_px.x()) * z / focal_px.x() - expected.x() - dx;
        const double y = (c.y - centre_px.y()) * z / focal_px.y() - expected.y() - dy;
        if (!face.bounds.Contains(x, y) || !face.IsSolidAt(x, y)) continue;
        ++on_solid;
        solid_measured += measured[i];
        solid_textureless += !measured[i] && !samples[i].textured ? 1 : 0;
      }
      if (on_solid == 0) continue;
      double share = static_cast<double>(solid_measured) / on_solid;
      int edges_seen = -1;
      bool by_edges = false;
      if (o.use_pocket_edges && share < o.min_measured_share && solid_textureless > 0) {
        edges_seen = edges.Seen(dx, dy);
        if (edges_seen >= 0 && edges_seen <= o.max_pocket_edges_seen) {
          share = static_cast<double>(solid_measured + solid_textureless) / on_solid;
          by_edges = true;
        }
      }
      if (!any_placement || share < r->measured_share) {
        r->measured_share = share;
        r->textureless_share = static_cast<double>(solid_textureless) / on_solid;
        r->pocket_edges_seen = edges_seen;
        r->ruled_out_by_edges = by_edges;
      }
      any_placement = true;
    }
  }
  return any_placement;
}

// The verdict, cameras first, then the scene; none when the window can show that the slot is
// empty.
void JudgeWindow(const WindowCheckOptions& o, double left_stddev, int max_d,
                 const std::vector<double>& offsets, bool any_placement, WindowCheckResult* r) {
  std::ostringstream why;
  why.setf(std::ios::fixed);
  why.precision(1);
  auto verdict = [&](Status status) {
    r->verdict = status;
    r->reason = why.str();
  };
  if (r->right_stddev_grey < o.min_window_stddev_grey) {
    why << "the right image is blank in the search window (mean grey " << r->right_mean_grey
        << ", standard deviation " << r->right_stddev_grey
        << "): a dead, covered or disconnected right camera";
    return verdict(Status::kBadInput);
  }
  if (left_stddev < o.min_window_stddev_grey) {
    why << "the left image is blank in the search window (standard deviation " << left_stddev
        << "): a dead, covered or disconnected left camera";
    return verdict(Status::kBadInput);
  }
  if (r->fault_searched >= o.min_fault_matches) {
    if (r->identical >= o.min_identical_share * r->fault_searched) {
      why << "the left and right images are the same image (" << r->identical << " of "
          << r->fault_searched << " blocks match at zero shift): one camera given twice";
      return verdict(Status::kBadInput);
    }
    if (r->fault_matched < o.min_matched_share * r->fault_searched) {
      why << "the right image does not show what the left one shows: " << r->fault_matched << " of "
          << r->fault_searched << " textured blocks of the window match within +-" << max_d
          << " px and +-" << o.search_rows_px
          << " rows (a dead, covered or blurred right camera, or images of different moments)";
      return verdict(Status::kBadInput);
    }
  }
  if (r->fault_matched >= o.min_fault_matches) {
    if (r->fault_negative >= o.max_negative_share * r->fault_matched) {
      why << "the left and right images look swapped: " << r->fault_negative << " of "
          << r->fault_matched << " matched blocks lie at negative disparities";
      return verdict(Status::kBadInput);
    }
    if (static_cast<int>(offsets.size()) >= o.min_fault_matches &&
        std::abs(r->row_offset_px) >= o.max_row_offset_px) {
      why.precision(2);
      why << "the right image is " << std::abs(r->row_offset_px) << " px "
          << (r->row_offset_px > 0 ? "below" : "above") << " the left one in the search window "
          << "(median of " << offsets.size() << " blocks; at most " << o.max_row_offset_px
          << " px): the rig's rectification no longer fits the cameras, recalibrate";
      return verdict(Status::kBadInput);
    }
  }
  if (!any_placement || r->measured_share < o.min_measured_share) {
    why << "cannot tell whether a pallet is there: where the face's boards and blocks could be, "
        << "the depth stage measured only " << Percent(r->measured_share) << " (at least "
        << Percent(o.min_measured_share) << " needed; " << Percent(r->textureless_share)
        << " too faint to match";
    if (r->lost_in_range > 0) {
      why << "; " << r->lost_in_range << " blocks match at the face's depth but were not measured";
    }
    if (r->pocket_edges_seen >= 0) {
      why << "; the image shows " << r->pocket_edges_seen << " of the pockets' 6 edges there";
    }
    why << ")";
    return verdict(Status::kLowConfidence);
  }
}

}  // namespace

WindowCheckResult CheckWindow(const WindowCheckOptions& o, const cv::Mat& left,
                              const cv::Mat& right, cv::Range rows, double grey_to_8bit,
                              const SearchWindow& window, const cv::Mat& disparity_px,
                              const PalletFace& face, const EnvelopeOptions& envelope,
                              const Eigen::Vector2d& focal_px, const Eigen::Vector2d& centre_px,
                              const Eigen::Vector3d& expected) {
  WindowCheckResult r;
  const cv::Rect roi = window.roi_px;
  if (!o.enabled || roi.area() <= 0 || left.type() != CV_32F || right.type() != CV_32F ||
      disparity_px.size() != roi.size() || !(expected.z() > 0)) {
    return r;
  }
  const int max_d = static_cast<int>(
      std::ceil(std::max(o.min_search_disparity_px, 2.0 * window.max_disparity_px)));

  // Both cameras' windows: the right one where the window's disparities put it.
  const int row0 = std::max(roi.y, rows.start), row1 = std::min(roi.y + roi.height, rows.end);
  if (row1 <= row0) return r;
  r.ran = true;
  const int right_x0 = std::max(0, roi.x - static_cast<int>(std::ceil(window.max_disparity_px)));
  const int right_x1 = std::min(
      right.cols, roi.x + roi.width - static_cast<int>(std::floor(window.min_disparity_px)));
  cv::Scalar mean, stddev;
  if (right_x1 > right_x0) {
    cv::meanStdDev(right(cv::Rect(right_x0, row0, right_x1 - right_x0, row1 - row0)), mean, stddev);
    r.right_mean_grey = mean[0] * grey_to_8bit;
    r.right_stddev_grey = stddev[0] * grey_to_8bit;
  }
  cv::meanStdDev(left(cv::Rect(roi.x, row0, roi.width, row1 - row0)), mean, stddev);
  const double left_stddev = stddev[0] * grey_to_8bit;
  const double left_mean = mean[0] * grey_to_8bit;

  const std::vector<Sample> samples =
      MapSamples(o, left, right, rows, grey_to_8bit, window, disparity_px);
  r.samples = static_cast<int>(samples.size());
  const std::vector<double> offsets = SearchFaults(o, left, right, rows, max_d, samples, &r);
  const std::vector<uint8_t> measured = MeasuredSamples(samples, window, &r);
  const locate::PocketEdgeProbe edges(o, left, rows, grey_to_8bit, left_mean, face, focal_px,
                                      centre_px, expected);
  const bool any_placement = WorstPlacement(o, samples, measured, edges, face, envelope, focal_px,
                                            centre_px, expected, &r);
  JudgeWindow(o, left_stddev, max_d, offsets, any_placement, &r);
  return r;
}

}  // namespace pallet
