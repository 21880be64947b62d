// The pockets of a detected face: each must show its void (seen through by the depth stage, or
// through the images), and the probe behind the face says whether something blocks it.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"
#include "../core/steady_clock.h"
#include "search_steps.h"

namespace pallet::locate {
namespace {

// The verdict of two pockets' voids: both closed at the face is no face; one shown neither open
// nor closed (and not dark beside the face, as in the pallet's shadow) cannot tell.
Verdict JudgeVoids(const PocketProbeOptions& o, const PocketVoids& v,
                   const std::array<bool, 2>& closed, const std::array<bool, 2>& unknown,
                   double solid_grey, double solid_ratio) {
  Verdict verdict;
  std::ostringstream text;
  text.precision(0);
  text.setf(std::ios::fixed);
  const std::array<PocketVoid, 2>& voids = v.voids;
  if (closed[0] && closed[1]) {
    text << "no pallet: a face without pockets (of what was measured inside them, "
         << voids[0].VoidShare() * 100 << "% and " << voids[1].VoidShare() * 100
         << "% lies behind the face; " << voids[0].OnPlaneShare() * 100 << "% and "
         << voids[1].OnPlaneShare() * 100 << "% of them on it)";
    verdict.decided = true;
    verdict.status = Status::kNoPallet;
    verdict.message = text.str();
    verdict.shown_not_there = true;
    return verdict;
  }
  for (int p = 0; p < 2; ++p) {
    if (!unknown[p]) continue;
    text << "cannot tell whether a pallet is there: the " << PocketName(p)
         << " pocket shows no void (evidence for " << voids[p].EvidenceShare() * 100
         << "% of it, at least " << o.min_void_evidence_share * 100 << "% needed, "
         << voids[p].VoidShare() * 100 << "% of that behind the face, at least "
         << o.min_void_share * 100 << "% needed; its inside at "
         << voids[p].mean_grey / std::max(1e-9, solid_grey) * 100
         << "% of the face's brightness, at most " << o.max_void_brightness * 100
         << "% for a shadowed void; the images through the face plane differ there "
         << voids[p].residual.Ratio() / std::max(1.0, solid_ratio) << " times as much as on the "
         << "face, at least " << o.void_min_residual_ratio
         << " needed), so a face with closed pockets would look the same";
    verdict.decided = true;
    verdict.status = Status::kLowConfidence;
    verdict.message = text.str();
    return verdict;
  }
  return verdict;
}

}  // namespace

double BlockedPocketShare(const PocketProbeOptions& o, const FaceTemplateOptions& t,
                          const Camera& camera, const cv::Mat& left, const cv::Mat& right,
                          cv::Range rows, const Pose& camera_from_pallet, const FaceRect& pocket) {
  const FaceRect core = pocket.Inset(t.pocket_inset_mm / 1000.0);
  double u_min = 1e18, u_max = -1e18, v_min = 1e18, v_max = -1e18;
  for (double x : {core.x_min, core.x_max}) {
    for (double y : {core.y_min, core.y_max}) {
      const Eigen::Vector3d p = camera_from_pallet * Eigen::Vector3d(x, y, 0.0);
      if (p.z() <= 0) return 0.0;
      const Eigen::Vector2d uv = camera.Project(p);
      u_min = std::min(u_min, uv.x());
      u_max = std::max(u_max, uv.x());
      v_min = std::min(v_min, uv.y());
      v_max = std::max(v_max, uv.y());
    }
  }
  const double z =
      (camera_from_pallet * Eigen::Vector3d(core.Center().x(), core.Center().y(), 0)).z();
  const double d_near = camera.fb / (z + t.void_depth_mm / 1000.0);
  const double d_far = camera.fb / (z + o.blocked_depth_mm / 1000.0);
  // Pixels of s x s: coordinates and sizes multiples of s, so the reduced grids line up.
  const int s = std::max(1, static_cast<int>(std::lround(o.probe_cell_mm / 1000.0 * camera.f / z)));
  auto up = [s](double v) { return s * static_cast<int>(std::ceil(v / s)); };
  auto down = [s](double v) { return s * static_cast<int>(std::floor(v / s)); };
  int x0 = up(u_min);
  const int x1 = std::min(down(u_max), down(left.cols));
  const int y0 = std::max(up(v_min), up(rows.start)), y1 = std::min(down(v_max), down(rows.end));
  // Rounded inwards, so the face itself (just nearer than d_near) and the pallet's own inner
  // parts (just deeper than d_far) stay out of the range.
  const int d_hi = down(d_near);
  const int d_lo = std::max(0, up(d_far));
  x0 = std::max(x0, d_hi);  // every shift stays inside the right image
  const int block = o.probe_block_px | 1;
  if (x1 - x0 < s * (2 * block + 4) || y1 - y0 < s * (2 * block + 4) || d_hi <= d_lo) return 0.0;

  const cv::Rect core_px(x0, y0, x1 - x0, y1 - y0);
  const cv::Rect strip_px(x0 - d_hi, y0, x1 - x0 + d_hi - d_lo, y1 - y0);
  cv::Mat l, r;
  cv::resize(left(core_px), l, cv::Size(core_px.width / s, core_px.height / s), 0, 0,
             cv::INTER_AREA);
  cv::resize(right(strip_px), r, cv::Size(strip_px.width / s, strip_px.height / s), 0, 0,
             cv::INTER_AREA);
  double max_grey = 0.0;
  cv::minMaxLoc(l, nullptr, &max_grey);
  const double scale = EightBitScale(max_grey);
  l *= scale;
  r *= scale;
  const cv::Size box(block, block);
  cv::Mat mean_l, mean_ll, var_l;
  cv::boxFilter(l, mean_l, CV_32F, box);
  cv::boxFilter(l.mul(l), mean_ll, CV_32F, box);
  var_l = mean_ll - mean_l.mul(mean_l);
  // The ZNCC of every pixel at every step; a pixel counts where its best step beats every step
  // more than one away by probe_uniqueness (a repetitive texture matches at several).
  const int steps = (d_hi - d_lo) / s + 1;
  std::vector<cv::Mat> scores(steps);
  const float min_var = 1.0f;  // grey levels squared: below this nothing can be matched
  for (int k = 0; k < steps; ++k) {
    const cv::Mat rk = r(cv::Rect(k, 0, l.cols, l.rows));
    cv::Mat mean_r, mean_rr, mean_lr;
    cv::boxFilter(rk, mean_r, CV_32F, box);
    cv::boxFilter(rk.mul(rk), mean_rr, CV_32F, box);
    cv::boxFilter(l.mul(rk), mean_lr, CV_32F, box);
    scores[k].create(l.size(), CV_32F);
    for (int y = 0; y < l.rows; ++y) {
      const float* ml = mean_l.ptr<float>(y);
      const float* vl = var_l.ptr<float>(y);
      const float* mr = mean_r.ptr<float>(y);
      const float* mrr = mean_rr.ptr<float>(y);
      const float* mlr = mean_lr.ptr<float>(y);
      float* out = scores[k].ptr<float>(y);
      for (int x = 0; x < l.cols; ++x) {
        const float vr = mrr[x] - mr[x] * mr[x];
        out[x] = vl[x] < min_var || vr < min_var ? -1.0f
                                                 : (mlr[x] - ml[x] * mr[x]) / std::sqrt(vl[x] * vr);
      }
    }
  }
  cv::Mat best(l.size(), CV_32F, cv::Scalar(-1.0f));
  cv::Mat best_k(l.size(), CV_32S, cv::Scalar(-1));
  for (int y = 0; y < l.rows; ++y) {
    for (int x = 0; x < l.cols; ++x) {
      int k_best = 0;
      for (int k = 1; k < steps; ++k) {
        if (scores[k].at<float>(y, x) > scores[k_best].at<float>(y, x)) k_best = k;
      }
      float second = -1.0f;
      for (int k = 0; k < steps; ++k) {
        if (std::abs(k - k_best) > 1) second = std::max(second, scores[k].at<float>(y, x));
      }
      const float top = scores[k_best].at<float>(y, x);
      if (top - second < o.probe_uniqueness) continue;
      best.at<float>(y, x) = top;
      best_k.at<int>(y, x) = k_best;
    }
  }
  // A blocking surface stands across the pocket: most of the matches at one depth (two
  // adjacent steps of s pixels), unlike the pallet's own inner walls, floor and deck, which the
  // pocket shows at grazing angles over a spread of depths.
  const int margin = block / 2;
  std::vector<int> histogram((d_hi - d_lo) / s + 3, 0);
  int inner = 0;
  for (int y = margin; y < l.rows - margin; ++y) {
    for (int x = margin; x < l.cols - margin; ++x) {
      ++inner;
      if (best.at<float>(y, x) >= o.probe_min_zncc) ++histogram[best_k.at<int>(y, x) + 1];
    }
  }
  int peak = 0;
  for (size_t k = 0; k + 1 < histogram.size(); ++k) {
    peak = std::max(peak, histogram[k] + histogram[k + 1]);
  }
  return inner > 0 ? static_cast<double>(peak) / inner : 0.0;
}

PocketVoids ExamineVoids(SearchFrame& f, const Pose& pose) {
  const PocketProbeOptions& o = f.options.pocket_probe;
  const FaceTemplateOptions& t = f.options.face_template;
  const auto start = SteadyClock::now();
  PocketVoids result;
  std::array<PocketVoid, 2>& voids = result.voids;
  VoidTest test;
  test.min_signal_ratio = o.void_min_signal_ratio;
  test.max_void_zncc = o.void_max_zncc;
  test.uniqueness_px = o.void_uniqueness_px;
  test.uniqueness = o.void_uniqueness;
  auto examine = [&](const PhotoEvidence* images) {
    for (int p = 0; p < 2; ++p) {
      voids[p] = ExaminePocket(o, t, f.options.plane.on_plane_mm, f.camera, f.stereo.cloud, images,
                               test, pose, f.face.pockets[p]);
    }
  };
  // The solid parts' disagreement through the plane: the reference for the pockets'.
  PlaneResidual solid_residual;
  auto open_by_windows = [&](const PocketVoid& v) {
    return v.EvidenceShare() >= o.min_void_evidence_share && v.VoidShare() >= o.min_void_share;
  };
  // A pocket is closed at the face only on the template's own terms (more than max_pocket_fill
  // of its core on the face plane).
  auto closed = [&](const PocketVoid& v) {
    return !open_by_windows(v) && v.OnPlaneShare() > t.max_pocket_fill;
  };
  auto open = [&](const PocketVoid& v) {
    return open_by_windows(v) || (!closed(v) && solid_residual.samples > 0 &&
                                  OffPlane(o, v.residual, solid_residual.Ratio()));
  };
  // The depth stage's points first; the images only where they do not show both voids.
  examine(nullptr);
  double solid_grey = 0.0;
  if (!open(voids[0]) || !open(voids[1])) {
    for (const FaceRect& rect : f.face.solid_rects) {
      solid_residual.Add(ResidualThroughPlane(f.camera, f.Photo(), pose, rect,
                                              t.pocket_inset_mm / 1000.0 / 2, o.void_sample_px,
                                              o.residual_tolerance_px));
    }
    examine(&f.Photo());
    solid_grey = MeanGrey(f.camera, f.Photo(), pose, f.face.solid_rects,
                          t.pocket_inset_mm / 1000.0 / 2, o.void_sample_px);
  }
  f.timings->Add("pocket_voids", MsSince(start));
  std::array<bool, 2> is_closed{}, unknown{};
  for (int p = 0; p < 2; ++p) {
    is_closed[p] = closed(voids[p]);
    // One neither shown open nor closed is open all the same when its inside is dark beside the
    // face (in the pallet's shadow), and otherwise cannot tell.
    unknown[p] = !open(voids[p]) && !is_closed[p] &&
                 !(solid_grey > 0 && voids[p].mean_grey <= o.max_void_brightness * solid_grey);
  }
  result.verdict = JudgeVoids(o, result, is_closed, unknown, solid_grey, solid_residual.Ratio());
  if (!result.verdict.decided) result.closed_at_face = is_closed;
  return result;
}

std::vector<std::string> ProbePockets(SearchFrame& f, const Detection& d, const PocketVoids& v,
                                      PalletEstimate* estimate) {
  const PocketProbeOptions& o = f.options.pocket_probe;
  const FaceTemplateOptions& t = f.options.face_template;
  const StereoResult& stereo = f.stereo;
  const auto start = SteadyClock::now();
  std::vector<std::string> blocked;
  std::array<double, 2> blocked_shares{0.0, 0.0};
  cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& range) {
    for (int p = range.start; p < range.end; ++p) {
      blocked_shares[p] =
          BlockedPocketShare(o, t, f.camera, stereo.left_rectified, stereo.right_rectified,
                             stereo.rows_read, estimate->camera_from_pallet, f.face.pockets[p]);
    }
  });
  for (int p = 0; p < 2; ++p) {
    PocketEstimate& pocket = estimate->pockets[p];
    const FaceRect& rect = f.face.pockets[p];
    pocket.center_m =
        estimate->camera_from_pallet * Eigen::Vector3d(rect.Center().x(), rect.Center().y(), 0.0);
    pocket.width_m = rect.Width();
    pocket.height_m = rect.Height();
    // (Where the template's occupancy came from the images, what the pocket's core showed of its
    // void: the depth stage's points, and windows that agree uniquely along the row.)
    pocket.face_fill = d.photo_occupancy ? v.voids[p].OnPlaneShare() : d.match.pocket_fill[p];
    pocket.blocked_share = blocked_shares[p];
    pocket.blocked = pocket.face_fill > t.max_pocket_fill || v.closed_at_face[p] ||
                     pocket.blocked_share >= o.min_blocked_share;
    if (!pocket.blocked) continue;
    std::ostringstream text;
    text.precision(0);
    text.setf(std::ios::fixed);
    text << "the " << PocketName(p) << " pocket is blocked (";
    if (pocket.face_fill > t.max_pocket_fill) {
      text << pocket.face_fill * 100 << "% of it closed at the face";
    } else if (v.closed_at_face[p]) {
      text << v.voids[p].OnPlaneShare() * 100 << "% of its inside measured on the face plane";
    } else {
      text << pocket.blocked_share * 100 << "% of it shows a surface within " << o.blocked_depth_mm
           << " mm behind the face";
    }
    text << ")";
    blocked.push_back(text.str());
  }
  f.timings->Add("pocket_probe", MsSince(start));
  return blocked;
}

}  // namespace pallet::locate
