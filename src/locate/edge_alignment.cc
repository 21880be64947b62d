// The edge alignment: a pose shifted (x, y, z in the camera frame, and turned about the pallet's
// vertical axis) to where the model's solid/void boundaries are strongest in both rectified
// images at once. Each edge sample's profile across the edge is read once in each image; a
// shift moves every sample along its profile, linearly in the shift, so the search over shifts
// only reads the profiles. The edges' steps add up over the whole face: a grain line along a
// board, or one knot, is short beside the face's outline and its pockets.
//
// The same search over the whole envelope is the detection of last resort (MatchFaceEdges,
// edge_detection.cc): a face the depth stage could not measure (painted, faint, dim) still shows
// its pockets' outlines.
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "locate_internal.h"

namespace pallet {

void EdgeAlignmentOptions::Check() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  auto share = [](double v) { return std::isfinite(v) && v >= 0 && v <= 1; };
  if (!positive(search_mm) || search_mm > 100) {
    throw std::invalid_argument("edge alignment: search_mm must be in (0, 100]");
  }
  if (!positive(spacing_mm) || !positive(step_px) || step_px > 2) {
    throw std::invalid_argument(
        "edge alignment: spacing_mm must be positive and step_px in (0, 2]");
  }
  if (half_length_px < 0 || half_length_px > 20) {
    throw std::invalid_argument("edge alignment: half_length_px must be in [0, 20]");
  }
  if (!positive(depth_step_mm) || !positive(yaw_step_deg) || !positive(coarse_factor) ||
      coarse_factor > 16 || !(coarse_yaw_step_deg >= yaw_step_deg) ||
      !std::isfinite(coarse_yaw_step_deg)) {
    throw std::invalid_argument(
        "edge alignment: depth_step_mm and yaw_step_deg must be positive, coarse_factor in "
        "(0, 16], coarse_yaw_step_deg at least yaw_step_deg");
  }
  if (!positive(polarity_segment_mm)) {
    throw std::invalid_argument("edge alignment: polarity_segment_mm must be positive");
  }
  if (!std::isfinite(min_edge_sigmas) || min_edge_sigmas < 0 || !share(min_edge_share) ||
      !share(max_solid_disagree_share)) {
    throw std::invalid_argument(
        "edge alignment: min_edge_sigmas must not be negative and the shares must be in [0, 1]");
  }
  if (max_missing_pocket_side_edges < 0) {
    throw std::invalid_argument(
        "edge alignment: max_missing_pocket_side_edges must not be negative");
  }
  if (min_textured_windows < 0) {
    throw std::invalid_argument("edge alignment: min_textured_windows must not be negative");
  }
  if (photo_sample_px < 1 || !positive(photo_min_signal_ratio)) {
    throw std::invalid_argument(
        "edge alignment: photo_sample_px must be at least 1, photo_min_signal_ratio positive");
  }
}

namespace locate {
namespace {

// A sample of a model edge: its profile across the edge (the derivative of the grey level
// towards the solid side, at offsets k * step from the starting projection) in each image, and
// how a shift (x, y, z in the camera frame, metres) and a yaw (radians) move it along the
// profile (pixels per unit).
struct EdgeSample {
  int edge = 0;
  int segment = 0;        // the stretch of the edge with one polarity
  bool across_y = false;  // a horizontal edge: fixes y
  std::vector<float> left, right;
  Eigen::Vector3d left_per_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d right_per_m = Eigen::Vector3d::Zero();
  double left_per_rad = 0.0, right_per_rad = 0.0;
};

// The derivative profile of `image` across the edge at `at` (normal g towards the solid side),
// averaged along it, on the 8-bit scale; 0 where it leaves the rows read or the image, empty
// when its own neighbourhood does.
std::vector<float> Profile(const cv::Mat& image, cv::Range rows, double scale,
                           const Eigen::Vector2d& at, const Eigen::Vector2d& g, int half_length,
                           double step, int n) {
  const Eigen::Vector2d tangent(-g.y(), g.x());
  const double near = half_length + 4.0;
  auto inside = [&](const Eigen::Vector2d& p, double margin) {
    return p.x() - margin >= 0 && p.x() + margin < image.cols - 1 && p.y() - margin >= rows.start &&
           p.y() + margin < rows.end - 1;
  };
  if (!inside(at, near)) return {};
  // Grey levels at offsets k * step, so that a difference over one pixel (half a pixel each way)
  // sits on k * step.
  const int half = std::max(1, static_cast<int>(std::lround(0.5 / step)));
  std::vector<float> grey(2 * (n + half) + 1);
  std::vector<char> known(grey.size(), 0);
  // Along an image axis (a face seen square on), the sums across the profile are those of the
  // pixels' lines across it at whole pixels, interpolated: each line is summed once.
  const bool along_x = g.y() == 0.0, along_y = g.x() == 0.0;
  std::vector<float> lines;  // the sums at whole pixels along the profile, from `first`
  int first = 0;
  if (along_x || along_y) {
    const double from = (along_x ? at.x() : at.y()) - (n + half) * step;
    const double to = (along_x ? at.x() : at.y()) + (n + half) * step;
    first = static_cast<int>(std::floor(from));
    const int last = static_cast<int>(std::floor(to)) + 1;
    const int limit = along_x ? image.cols : image.rows;
    lines.assign(last - first + 1, 0.0f);
    // Across: the tangent's offsets -half_length..half_length about the profile's line.
    const double across = along_x ? at.y() : at.x();
    const int a0 = static_cast<int>(std::floor(across));
    const float w = static_cast<float>(across - a0);
    for (int i = first; i <= last; ++i) {
      if (i < 0 || i >= limit) continue;
      float sum = 0.0f;
      for (int t = -half_length; t <= half_length; ++t) {
        const int c = a0 + t;
        if (along_x) {
          if (c < 0 || c + 1 >= image.rows) continue;
          sum += (1 - w) * image.ptr<float>(c)[i] + w * image.ptr<float>(c + 1)[i];
        } else {
          if (c < 0 || c + 1 >= image.cols) continue;
          const float* row = image.ptr<float>(i);
          sum += (1 - w) * row[c] + w * row[c + 1];
        }
      }
      lines[i - first] = sum;
    }
  }
  for (int k = -(n + half); k <= n + half; ++k) {
    const Eigen::Vector2d centre = at + (k * step) * g;
    if (!inside(centre, half_length + 1.0)) continue;
    float sum = 0.0f;
    if (!lines.empty()) {
      const double position = along_x ? centre.x() : centre.y();
      const int i = static_cast<int>(std::floor(position));
      const float w = static_cast<float>(position - i);
      sum = (1 - w) * lines[i - first] + w * lines[i + 1 - first];
    } else {
      for (int t = -half_length; t <= half_length; ++t) {
        const Eigen::Vector2d p = centre + t * tangent;
        sum += BilinearAt(image, p.x(), p.y());
      }
    }
    grey[k + n + half] = static_cast<float>(sum * scale / (2 * half_length + 1));
    known[k + n + half] = 1;
  }
  std::vector<float> derivative(2 * n + 1, 0.0f);
  for (int k = -n; k <= n; ++k) {
    if (known[k + n + 2 * half] && known[k + n]) {
      derivative[k + n] = grey[k + n + 2 * half] - grey[k + n];
    }
  }
  return derivative;
}

// The profile averaged over `width` samples (a box), for the coarse search's larger steps.
std::vector<float> Smoothed(const std::vector<float>& profile, int width) {
  if (width <= 1) return profile;
  std::vector<float> out(profile.size(), 0.0f);
  const int r = width / 2;
  for (int k = 0; k < static_cast<int>(profile.size()); ++k) {
    float sum = 0.0f;
    int count = 0;
    for (int j = std::max(0, k - r); j <= std::min(static_cast<int>(profile.size()) - 1, k + r);
         ++j) {
      sum += profile[j];
      ++count;
    }
    out[k] = sum / count;
  }
  return out;
}

// Linear interpolation of a profile at offset s (pixels); 0 beyond it.
float At(const std::vector<float>& profile, double s, double step, int n) {
  const double k = s / step + n;
  const int k0 = static_cast<int>(std::floor(k));
  if (k0 < 0 || k0 + 1 >= static_cast<int>(profile.size())) return 0.0f;
  const float w = static_cast<float>(k - k0);
  return (1 - w) * profile[k0] + w * profile[k0 + 1];
}

// A hypothesis: shift (camera frame, metres) and yaw (radians) from the starting pose.
struct Hypothesis {
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  double yaw = 0.0;
};

class Aligner {
 public:
  Aligner(const EdgeAlignmentOptions& o, const PalletFace& face, const Camera& camera,
          const PhotoEvidence& images, const Pose& start, const AlignmentRange& range)
      : o_(o) {
    const double z = start.translation().z();
    px_per_m_ = camera.f / z;
    // Profiles long enough for the largest move of any sample (a depth shift or a yaw moves the
    // outer edges too).
    const double half_width = face.width_m / 2;
    const double reach_px =
        px_per_m_ * (std::max(range.lateral_m, range.vertical_m) + half_width / z * range.depth_m +
                     half_width * range.yaw_rad * 1.2) +
        2.0 * o.coarse_factor + 2.0;
    n_ = static_cast<int>(std::ceil(reach_px / o.step_px));
    edges_ = static_cast<int>(face.edges.size());
    // The samples: every spacing_mm along each edge, in stretches of polarity_segment_mm.
    struct Seed {
      int edge, segment;
      Eigen::Vector3d q;
      Eigen::Vector2d solid;
    };
    std::vector<Seed> seeds;
    pocket_edge_.assign(edges_, false);
    side_edge_.assign(edges_, false);
    const int per_segment =
        std::max(1, static_cast<int>(std::lround(o.polarity_segment_mm / o.spacing_mm)));
    for (int k = 0; k < edges_; ++k) {
      const FaceEdge& edge = face.edges[k];
      const Eigen::Vector2d mid = 0.5 * (edge.a + edge.b);
      const Eigen::Vector2d void_side = mid - 0.002 * edge.solid_side;
      for (const FaceRect& p : face.pockets) {
        pocket_edge_[k] = pocket_edge_[k] || p.Contains(void_side.x(), void_side.y());
      }
      side_edge_[k] = std::abs(edge.b.x() - edge.a.x()) < std::abs(edge.b.y() - edge.a.y());
      const double length = (edge.b - edge.a).norm();
      const int count = static_cast<int>(std::floor(length / (o.spacing_mm / 1000.0)));
      // Stretches of about per_segment samples each.
      const int stretches = std::max(1, (count + per_segment / 2) / per_segment);
      for (int s = 0; s < count; ++s) {
        const Eigen::Vector2d q2 = edge.a + ((s + 0.5) / count) * (edge.b - edge.a);
        seeds.push_back({k, segments_ + s * stretches / std::max(1, count),
                         Eigen::Vector3d(q2.x(), q2.y(), 0.0), edge.solid_side});
      }
      segments_ += stretches;
    }
    // The yaw's axis: the pallet's y (its vertical) in the camera frame, through its origin.
    const Eigen::Vector3d axis = start.linear().col(1);
    std::vector<EdgeSample> samples(seeds.size());
    std::vector<char> usable(seeds.size(), 0);
    cv::parallel_for_(cv::Range(0, static_cast<int>(seeds.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const Seed& seed = seeds[i];
        const Eigen::Vector3d p = start * seed.q;
        if (p.z() <= 0) continue;
        const Eigen::Vector2d uv = camera.Project(p);
        const Eigen::Vector3d solid_q =
            seed.q + 0.001 * Eigen::Vector3d(seed.solid.x(), seed.solid.y(), 0.0);
        const Eigen::Vector2d g = (camera.Project(start * solid_q) - uv).normalized();
        const Eigen::Vector2d uv_right(uv.x() - camera.fb / p.z(), uv.y());
        EdgeSample& sample = samples[i];
        sample.edge = seed.edge;
        sample.segment = seed.segment;
        sample.across_y = std::abs(g.y()) > std::abs(g.x());
        sample.left =
            Profile(images.left, images.rows, images.scale, uv, g, o.half_length_px, o.step_px, n_);
        sample.right = Profile(images.right, images.rows, images.scale, uv_right, g,
                               o.half_length_px, o.step_px, n_);
        if (sample.left.empty() || sample.right.empty()) continue;
        // d(u, v)/d(x, y, z) of the left projection, and of the right one (u - f b / z).
        const double iz = 1.0 / p.z();
        const Eigen::Vector3d du(camera.f * iz, 0.0, -camera.f * p.x() * iz * iz);
        const Eigen::Vector3d dv(0.0, camera.fy * iz, -camera.fy * p.y() * iz * iz);
        const Eigen::Vector3d du_right = du + Eigen::Vector3d(0.0, 0.0, camera.fb * iz * iz);
        sample.left_per_m = g.x() * du + g.y() * dv;
        sample.right_per_m = g.x() * du_right + g.y() * dv;
        const Eigen::Vector3d moved = axis.cross(p - start.translation());  // per radian
        sample.left_per_rad = sample.left_per_m.dot(moved);
        sample.right_per_rad = sample.right_per_m.dot(moved);
        usable[i] = 1;
      }
    });
    for (size_t i = 0; i < samples.size(); ++i) {
      if (usable[i]) samples_.push_back(std::move(samples[i]));
    }
    sums_.assign(2 * segments_, 0.0);
    Merge(range);
  }

  int samples() const { return static_cast<int>(samples_.size()); }
  int Across(bool across_y) const {
    int count = 0;
    for (const EdgeSample& s : samples_) count += s.across_y == across_y ? 1 : 0;
    return count;
  }
  double px_per_m() const { return px_per_m_; }

  // The profiles averaged over `width` samples (or the plain ones for width 1).
  void Smooth(int width) {
    smoothed_.clear();
    if (width <= 1) return;
    for (const EdgeSample& s : merged_) {
      smoothed_.push_back({Smoothed(s.left, width), Smoothed(s.right, width)});
    }
  }

  // The score of a hypothesis over the samples of one direction: per stretch and image, the sum
  // of the steps (one polarity each), its magnitude added up. (The two images see the void side
  // of an edge from two places: what lies behind a pocket's end differs between them.)
  double Score(const Hypothesis& h, bool across_y) {
    for (const int i : of_direction_[across_y ? 1 : 0]) {
      const EdgeSample& s = merged_[i];
      const std::vector<float>& left = smoothed_.empty() ? s.left : smoothed_[i].first;
      const std::vector<float>& right = smoothed_.empty() ? s.right : smoothed_[i].second;
      sums_[2 * s.segment] +=
          At(left, s.left_per_m.dot(h.shift) + s.left_per_rad * h.yaw, o_.step_px, n_);
      sums_[2 * s.segment + 1] +=
          At(right, s.right_per_m.dot(h.shift) + s.right_per_rad * h.yaw, o_.step_px, n_);
    }
    double total = 0.0;
    for (const int segment : segments_of_direction_[across_y ? 1 : 0]) {
      total += std::abs(sums_[2 * segment]) + std::abs(sums_[2 * segment + 1]);
      sums_[2 * segment] = sums_[2 * segment + 1] = 0.0;
    }
    return total;
  }
  double Score(const Hypothesis& h) { return Score(h, true) + Score(h, false); }

  // Per model edge at `h`: the mean step in each image (each stretch with its own polarity
  // there), the number of samples behind it, and the share of the noise of one
  // sample's step that the choice of signs adds to that mean where there is no edge.
  void EdgeSteps(const Hypothesis& h, std::vector<double>* left, std::vector<double>* right,
                 std::vector<int>* count, std::vector<double>* noise_bias) const {
    std::vector<double> seg_left(segments_, 0.0), seg_right(segments_, 0.0);
    std::vector<int> seg_count(segments_, 0), seg_edge(segments_, 0);
    for (const EdgeSample& s : samples_) {
      seg_left[s.segment] +=
          At(s.left, s.left_per_m.dot(h.shift) + s.left_per_rad * h.yaw, o_.step_px, n_);
      seg_right[s.segment] +=
          At(s.right, s.right_per_m.dot(h.shift) + s.right_per_rad * h.yaw, o_.step_px, n_);
      ++seg_count[s.segment];
      seg_edge[s.segment] = s.edge;
    }
    left->assign(edges_, 0.0);
    right->assign(edges_, 0.0);
    count->assign(edges_, 0);
    noise_bias->assign(edges_, 0.0);
    for (int j = 0; j < segments_; ++j) {
      if (seg_count[j] == 0) continue;
      const int k = seg_edge[j];
      (*left)[k] += std::abs(seg_left[j]);
      (*right)[k] += std::abs(seg_right[j]);
      (*count)[k] += seg_count[j];
      // Without an edge, E|L| = sqrt(2 n / pi) for the sum of n samples of unit noise each.
      (*noise_bias)[k] += std::sqrt(2.0 * seg_count[j] / M_PI);
    }
    for (int k = 0; k < edges_; ++k) {
      if ((*count)[k] == 0) continue;
      (*left)[k] /= (*count)[k];
      (*right)[k] /= (*count)[k];
      (*noise_bias)[k] /= (*count)[k];
    }
  }
  bool PocketEdge(int k) const { return pocket_edge_[k]; }
  bool SideEdge(int k) const { return side_edge_[k]; }
  int edges() const { return edges_; }

 private:
  // The samples of one stretch that every hypothesis of the search moves alike (along a vertical
  // edge, a shift or a yaw moves all its samples by the same offset; along a horizontal one
  // nearly so) score as one: their profiles added up (interpolation and smoothing are linear).
  // A sample whose move differs from its stretch's by more than kMergeTolerancePx anywhere in
  // `range` keeps its own profile.
  void Merge(const AlignmentRange& range) {
    constexpr double kMergeTolerancePx = 0.05;
    const Eigen::Vector3d reach(range.lateral_m, range.vertical_m, range.depth_m);
    auto differs = [&](const EdgeSample& a, const EdgeSample& b) {
      const double left = (a.left_per_m - b.left_per_m).cwiseAbs().dot(reach) +
                          std::abs(a.left_per_rad - b.left_per_rad) * range.yaw_rad;
      const double right = (a.right_per_m - b.right_per_m).cwiseAbs().dot(reach) +
                           std::abs(a.right_per_rad - b.right_per_rad) * range.yaw_rad;
      return std::max(left, right) > kMergeTolerancePx;
    };
    merged_.clear();
    std::vector<int> first_of_segment(segments_, -1);
    for (const EdgeSample& s : samples_) {
      int& first = first_of_segment[s.segment];
      if (first >= 0 && merged_[first].across_y == s.across_y && !differs(merged_[first], s)) {
        EdgeSample& m = merged_[first];
        for (size_t k = 0; k < m.left.size(); ++k) {
          m.left[k] += s.left[k];
          m.right[k] += s.right[k];
        }
        continue;
      }
      if (first < 0) first = static_cast<int>(merged_.size());
      merged_.push_back(s);
    }
    for (int d = 0; d < 2; ++d) {
      of_direction_[d].clear();
      segments_of_direction_[d].clear();
    }
    std::vector<char> listed(2 * segments_, 0);
    for (size_t i = 0; i < merged_.size(); ++i) {
      const int d = merged_[i].across_y ? 1 : 0;
      of_direction_[d].push_back(static_cast<int>(i));
      char& seen = listed[2 * merged_[i].segment + d];
      if (!seen) segments_of_direction_[d].push_back(merged_[i].segment);
      seen = 1;
    }
  }

  const EdgeAlignmentOptions& o_;
  double px_per_m_ = 1.0;
  int n_ = 0;
  int edges_ = 0, segments_ = 0;
  std::vector<bool> pocket_edge_, side_edge_;  // a pocket's edge; vertical on the face
  std::vector<EdgeSample> samples_;
  std::vector<EdgeSample> merged_;  // for the search's scores
  // merged_'s entries and stretches of each direction (0 vertical edges, 1 horizontal ones).
  std::array<std::vector<int>, 2> of_direction_, segments_of_direction_;
  std::vector<std::pair<std::vector<float>, std::vector<float>>> smoothed_;
  std::vector<double> sums_;
};

// The best value of `score` over k in [-steps, steps] (k * unit), refined by the parabola through
// its neighbours; returns the offset in units.
template <typename Score>
double Search1D(int steps, double unit, Score score, double* best_value) {
  std::vector<double> values(2 * steps + 1);
  int best = 0;
  for (int k = -steps; k <= steps; ++k) {
    values[k + steps] = score(k * unit);
    if (values[k + steps] > values[best]) best = k + steps;
  }
  double offset = 0.0;
  if (best > 0 && best + 1 < static_cast<int>(values.size())) {
    offset = ParabolaPeakOffset(values[best - 1], values[best], values[best + 1]);
  }
  *best_value = values[best];
  return (best - steps + offset) * unit;
}

// Each edge's evidence at `h`: its mean step against the noise of a mean over its samples, into
// the counts of edges seen and present.
void CountEdgeEvidence(const EdgeAlignmentOptions& o, const PhotoEvidence& images,
                       const Hypothesis& h, Aligner* aligner_in, EdgeAlignment* out_in) {
  Aligner& aligner = *aligner_in;
  EdgeAlignment& out = *out_in;
  std::vector<double> left_mean, right_mean, noise_bias;
  std::vector<int> count;
  aligner.EdgeSteps(h, &left_mean, &right_mean, &count, &noise_bias);
  const float grey =
      static_cast<float>(cv::mean(images.left(cv::Rect(0, images.rows.start, images.left.cols,
                                                       images.rows.end - images.rows.start)))[0] *
                         images.scale);
  // One sample's step: the difference of two averages over 2 h + 1 pixels.
  const double sample_sigma = std::sqrt(2.0 * images.noise.At(grey) / (2 * o.half_length_px + 1));
  // The spread of |L| about its mean, for unit noise: sqrt(1 - 2 / pi).
  const double spread = std::sqrt(1.0 - 2.0 / M_PI);
  for (int k = 0; k < aligner.edges(); ++k) {
    if (count[k] == 0) continue;
    // Present in both images: the edge lies at the face's depth.
    const double sigma = spread * sample_sigma / std::sqrt(static_cast<double>(count[k]));
    const double step = std::min(left_mean[k], right_mean[k]);
    const bool present = step >= noise_bias[k] * sample_sigma + o.min_edge_sigmas * sigma;
    ++out.edges_seen;
    out.edges_present += present ? 1 : 0;
    if (aligner.PocketEdge(k)) {
      ++out.pocket_edges_seen;
      out.pocket_edges_present += present ? 1 : 0;
      if (aligner.SideEdge(k) && !present) ++out.pocket_side_edges_missing;
    }
  }
}

}  // namespace

EdgeAlignment AlignFaceEdges(const EdgeAlignmentOptions& o, const PalletFace& face,
                             const Camera& camera, const PhotoEvidence& images, const Pose& start,
                             const AlignmentRange& range) {
  EdgeAlignment out;
  out.camera_from_pallet = start;
  if (!(start.translation().z() > 0)) return out;
  Aligner aligner(o, face, camera, images, start, range);
  out.samples = aligner.samples();
  if (aligner.Across(false) < 4 || aligner.Across(true) < 4) return out;

  const double lateral_unit = o.step_px / aligner.px_per_m();
  const double depth_unit = o.depth_step_mm / 1000.0;
  const double yaw_unit = o.yaw_step_deg * M_PI / 180.0;
  auto steps = [](double range, double unit) {
    return range > 0 ? static_cast<int>(std::ceil(range / unit)) : 0;
  };
  Hypothesis h;
  double value = 0.0;
  // y from the horizontal edges alone (they barely move with x, z or the yaw).
  // (Around the current y: the searches after the first refine it.)
  auto search_y = [&](double range_m) {
    const double y0 = h.shift.y();
    h.shift.y() = y0 + Search1D(
                           steps(range_m, lateral_unit), lateral_unit,
                           [&](double dy) {
                             Hypothesis t = h;
                             t.shift.y() = y0 + dy;
                             return aligner.Score(t, true);
                           },
                           &value);
  };
  // x, z and the yaw from the vertical edges: their left positions fix x, their disparity z.
  auto search_xz_yaw = [&](double lateral_m, double depth_m, double yaw_rad, int factor,
                           double yu) {
    const Hypothesis centre = h;
    const double lu = lateral_unit * factor, du = depth_unit * factor;
    const int nx = steps(lateral_m, lu), nz = steps(depth_m, du), ny = steps(yaw_rad, yu);
    double best = -1.0;
    Hypothesis best_h = centre;
    for (int a = -ny; a <= ny; ++a) {
      for (int k = -nz; k <= nz; ++k) {
        for (int i = -nx; i <= nx; ++i) {
          Hypothesis t = centre;
          t.shift.x() += i * lu;
          t.shift.z() += k * du;
          t.yaw += a * yu;
          const double v = aligner.Score(t, false);
          if (v > best) {
            best = v;
            best_h = t;
          }
        }
      }
    }
    h = best_h;
  };
  const bool wide = range.yaw_rad > 0;
  if (wide) {
    // Coarse steps on smoothed profiles over the whole range, then the fine steps near the best.
    const int factor = std::max(1, static_cast<int>(std::lround(o.coarse_factor)));
    aligner.Smooth(factor * 2 + 1);
    const double coarse_yaw_unit = o.coarse_yaw_step_deg * M_PI / 180.0;
    search_y(range.vertical_m);
    search_xz_yaw(range.lateral_m, range.depth_m, range.yaw_rad, factor, coarse_yaw_unit);
    aligner.Smooth(1);
    search_y(factor * lateral_unit * 2);
    search_xz_yaw(factor * lateral_unit, factor * depth_unit, coarse_yaw_unit, 1, yaw_unit);
  } else {
    search_y(range.vertical_m);
    search_xz_yaw(range.lateral_m, range.depth_m, 0.0, 1, yaw_unit);
  }
  search_y(2 * lateral_unit * 4);
  // Sub-step x and z: the parabolas through the neighbours.
  {
    const Hypothesis centre = h;
    auto along = [&](int axis, double unit) {
      auto at = [&](double d) {
        Hypothesis t = centre;
        t.shift[axis] += d;
        return aligner.Score(t, false);
      };
      return ParabolaPeakOffset(at(-unit), at(0.0), at(unit)) * unit;
    };
    h.shift.x() += along(0, lateral_unit);
    h.shift.z() += along(2, depth_unit);
    if (wide) {
      h.yaw += ParabolaPeakOffset(aligner.Score({centre.shift, centre.yaw - yaw_unit}, false),
                                  aligner.Score(centre, false),
                                  aligner.Score({centre.shift, centre.yaw + yaw_unit}, false)) *
               yaw_unit;
    }
  }
  out.shift_m = h.shift;
  out.yaw_rad = h.yaw;
  const double margin = 0.95;
  out.at_search_edge = std::abs(h.shift.x()) > margin * range.lateral_m ||
                       std::abs(h.shift.y()) > margin * range.vertical_m ||
                       std::abs(h.shift.z()) > margin * range.depth_m ||
                       (range.yaw_rad > 0 && std::abs(h.yaw) > margin * range.yaw_rad);
  // The pose: turned about the pallet's vertical through its origin, then shifted.
  Pose pose = start;
  pose.linear() =
      Eigen::AngleAxisd(h.yaw, start.linear().col(1)).toRotationMatrix() * start.linear();
  pose.translation() = start.translation() + h.shift;
  out.camera_from_pallet = pose;

  CountEdgeEvidence(o, images, h, &aligner, &out);
  out.ok = true;
  return out;
}

bool ShowsPocketEdges(const EdgeAlignment& a, int max_missing_side_edges) {
  const int missing = a.pocket_edges_seen - a.pocket_edges_present;
  return a.ok && a.edges_seen > 0 &&
         (missing == 0 ||
          (missing == a.pocket_side_edges_missing && missing <= max_missing_side_edges));
}

bool ShowsFaceEdges(const EdgeAlignmentOptions& o, const EdgeAlignment& a,
                    int max_missing_side_edges) {
  return ShowsPocketEdges(a, max_missing_side_edges) &&
         a.edges_present >= o.min_edge_share * a.edges_seen;
}

}  // namespace locate
}  // namespace pallet
