// The depth stage (and, with --locate, the localizer) over randomly drawn appearances (issue 15):
// every frame draws the pallet's material, the load and the exposure (scene key `appearance`),
// and a placement within the envelope (+-25 x +-20 x +-20 mm, yaw +-3 deg). Per frame: what was
// drawn, the window's mean grey and saturated share, the share of valid face pixels overall and
// on the worst part (each deck, stringer, bottom board and block of the face alone), the
// disparity error's RMS and bias against the truth, the share of pocket pixels given the face's
// depth, and with --locate the status and the pose errors. A summary per side closes the table.
// Face pixels: truth-labelled face pixels whose 3x3 neighbourhood is all face, assigned to the
// part whose face rectangle holds them more than 2 px inside its edges; pockets as in
// stereo_accuracy_table.
// Usage: appearance_table [--side short|long|both] [--frames N] [--seed S] [--locate]
//                         [--scene SCENE.yaml] [--verbose] [--completion] (and the matcher's
//                         settings, see --help); --dump DIR writes each window and its valid
//                         pixels (green measured, blue plane-completed, red off the truth);
//                         --bound adds what any matcher could measure (see MeasurableMask);
//                         --window-check the window check on every frame (g_window_check).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/locate/localizer.h"
#include "pallet/locate/window_check.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/stereo_matcher.h"
#include "pallet/synth/renderer.h"

#include "bench_args.h"

namespace {

using namespace pallet;

std::string g_dump_dir;  // --dump: each frame's window and valid pixels as pictures

struct FrameRow {
  double mean_grey = 0, saturated = 0;
  double valid = 0, worst_part = 0, rms = 0, bias = 0, pocket = 0;
  std::string worst_part_name;
  int face_pixels = 0, valid_pixels = 0;
  int part_pixels_total = 0;
};

std::string PartName(const PalletFace& face, int solid) {
  const PalletPart& part = face.parts[face.solid_part_indices[solid]];
  return std::string(ToString(part.kind)) + std::to_string(part.index);
}

// Each face pixel's part (an index into the face's solid parts, -1 for none) and the eroded
// face mask. Face pixels: truth-labelled face pixels whose 3x3 neighbourhood is all face;
// a part holds them more than 2 px inside its edges.
struct FaceParts {
  cv::Mat face_mask;  // CV_8U, full image
  cv::Mat part;       // CV_32S, full image, -1 off the parts
  size_t count = 0;
};

FaceParts LabelParts(const RenderedFrame& frame, const cv::Rect& roi) {
  FaceParts fp;
  const PalletFace& face = StandardEurPallet().Face(frame.side);
  fp.face_mask = frame.truth_labels == static_cast<uint8_t>(SurfaceLabel::kPalletFace);
  cv::erode(fp.face_mask, fp.face_mask, cv::Mat::ones(3, 3, CV_8U));
  fp.part = cv::Mat(frame.truth_labels.size(), CV_32S, cv::Scalar(-1));
  fp.count = face.solid_rects.size();
  const Rectification& rect = frame.rectification;
  const double f = rect.FocalPx(), cx = rect.CxPx(), cy = rect.CyPx();
  const Pose pallet_from_camera = frame.camera_from_pallet.inverse();
  for (int y = roi.y; y < roi.br().y; ++y) {
    for (int x = roi.x; x < roi.br().x; ++x) {
      if (!fp.face_mask.at<uint8_t>(y, x)) continue;
      // Which part: the pixel's point on the face, in the pallet frame.
      const double z = frame.truth_depth_m.at<float>(y, x);
      const Eigen::Vector3d p =
          pallet_from_camera * Eigen::Vector3d((x - cx) * z / f, (y - cy) * z / f, z);
      const double margin = 2.0 * z / f;
      for (size_t i = 0; i < fp.count; ++i) {
        if (face.solid_rects[i].Inset(margin).Contains(p.x(), p.y())) {
          fp.part.at<int>(y, x) = static_cast<int>(i);
          break;
        }
      }
    }
  }
  return fp;
}

// The share of face pixels where `is_set` holds, overall and on the worst part (parts of fewer
// than 50 pixels, slivers cut by the window's edge, are left out).
struct PartShares {
  int face_pixels = 0, set_pixels = 0;
  double overall = 0, worst_part = 100.0;
  std::string worst_part_name;
};

template <typename Predicate>
PartShares SharesByPart(const RenderedFrame& frame, const cv::Rect& roi, const FaceParts& fp,
                        Predicate is_set) {
  PartShares out;
  std::vector<int> part_n(fp.count, 0), part_set(fp.count, 0);
  for (int y = roi.y; y < roi.br().y; ++y) {
    for (int x = roi.x; x < roi.br().x; ++x) {
      if (!fp.face_mask.at<uint8_t>(y, x)) continue;
      const bool set = is_set(x, y);
      ++out.face_pixels;
      out.set_pixels += set;
      const int i = fp.part.at<int>(y, x);
      if (i < 0) continue;
      ++part_n[i];
      part_set[i] += set;
    }
  }
  out.overall = 100.0 * out.set_pixels / std::max(1, out.face_pixels);
  const PalletFace& face = StandardEurPallet().Face(frame.side);
  for (size_t i = 0; i < fp.count; ++i) {
    if (part_n[i] < 50) continue;
    const double share = 100.0 * part_set[i] / part_n[i];
    if (share < out.worst_part) {
      out.worst_part = share;
      out.worst_part_name = PartName(face, static_cast<int>(i));
    }
  }
  return out;
}

FrameRow Measure(const RenderedFrame& frame, const StereoResult& r, const FaceParts& fp) {
  FrameRow row;
  const cv::Rect roi = r.window.roi_px;
  const Rectification& rect = frame.rectification;
  const double f = rect.FocalPx();
  double sum = 0, sum2 = 0, grey_sum = 0;
  int grey_n = 0, saturated = 0;
  const double max_grey = frame.left.depth() == CV_16U ? 65535.0 : 255.0;
  for (int y = roi.y; y < roi.br().y; ++y) {
    for (int x = roi.x; x < roi.br().x; ++x) {
      const double g = frame.left.depth() == CV_16U ? frame.left.at<uint16_t>(y, x)
                                                    : frame.left.at<uint8_t>(y, x);
      grey_sum += g * 255.0 / max_grey;
      ++grey_n;
      saturated += g >= max_grey;
      if (!fp.face_mask.at<uint8_t>(y, x)) continue;
      const float d = r.disparity.disparity_px.at<float>(y - roi.y, x - roi.x);
      if (std::isfinite(d)) {
        const double e = d - frame.truth_disparity_px.at<float>(y, x);
        sum += e;
        sum2 += e * e;
      }
    }
  }
  const PartShares shares = SharesByPart(frame, roi, fp, [&](int x, int y) {
    return std::isfinite(r.disparity.disparity_px.at<float>(y - roi.y, x - roi.x));
  });
  row.face_pixels = shares.face_pixels;
  row.valid_pixels = shares.set_pixels;
  row.mean_grey = grey_sum / std::max(1, grey_n);
  row.saturated = 100.0 * saturated / std::max(1, grey_n);
  row.valid = shares.overall;
  row.rms = std::sqrt(sum2 / std::max(1, row.valid_pixels));
  row.bias = sum / std::max(1, row.valid_pixels);
  row.worst_part = shares.worst_part;
  row.worst_part_name = shares.worst_part_name;
  // Pockets: pixels more than 2 px inside the pockets' rectangles that see the void.
  const double fb = f * rect.BaselineM();
  const double face_z = frame.camera_from_pallet.translation().z();
  int pocket = 0, at_face = 0;
  for (const PocketTruth& pt : frame.pockets) {
    const cv::Rect2d& b = pt.bounding_box_px;
    for (int y = static_cast<int>(std::ceil(b.y + 2)); y < b.br().y - 2; ++y) {
      for (int x = static_cast<int>(std::ceil(b.x + 2)); x < b.br().x - 2; ++x) {
        if (!roi.contains({x, y}) || fp.face_mask.at<uint8_t>(y, x) ||
            !(frame.truth_depth_m.at<float>(y, x) > face_z + 0.030)) {
          continue;
        }
        ++pocket;
        const float d = r.disparity.disparity_px.at<float>(y - roi.y, x - roi.x);
        at_face += std::isfinite(d) && std::abs(fb / d - face_z) < 0.030;
      }
    }
  }
  row.pocket = 100.0 * at_face / std::max(1, pocket);
  return row;
}

// --bound: what any matcher could measure (issue 15's depth-stage target). The frame rendered
// again without noise gives each pixel's expected grey value and, by the sensor model, its noise
// variance. For a window of `window_px` on the face (only face pixels of the window count: the
// best support a matcher could choose) the linearised least-squares disparity of two noisy
// views has the variance sum(2 var g^2) / (sum g^2)^2, g the noise-free horizontal gradient; no
// unbiased matcher with that support does better (Cramer-Rao). A pixel is measurable when that
// 1-sigma is at most `max_sigma_px`. Saturated pixels carry no gradient.
cv::Mat MeasurableMask(const cv::Mat& clean, const SensorOptions& sensor, const cv::Mat& face_mask,
                       int window_px, double max_sigma_px) {
  const double k = sensor.system_gain_dn_per_e, max_grey = sensor.MaxGreyValue();
  cv::Mat g2(clean.size(), CV_32F, cv::Scalar(0)), weighted(clean.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < clean.rows; ++y) {
    for (int x = 1; x + 1 < clean.cols; ++x) {
      if (!face_mask.at<uint8_t>(y, x)) continue;
      const float l = clean.at<float>(y, x - 1), c = clean.at<float>(y, x),
                  r = clean.at<float>(y, x + 1);
      if (std::max({l, c, r}) >= max_grey - 0.5) continue;
      const double g = 0.5 * (r - l);
      const double var = k * k * sensor.dark_noise_e * sensor.dark_noise_e +
                         k * std::max(0.0, c - k * sensor.dark_signal_e) + 1.0 / 12.0;
      g2.at<float>(y, x) = static_cast<float>(g * g);
      weighted.at<float>(y, x) = static_cast<float>(2.0 * var * g * g);
    }
  }
  const cv::Size w(window_px, window_px);
  cv::boxFilter(g2, g2, CV_32F, w, cv::Point(-1, -1), false);
  cv::boxFilter(weighted, weighted, CV_32F, w, cv::Point(-1, -1), false);
  cv::Mat out(clean.size(), CV_8U, cv::Scalar(0));
  const double max_var = max_sigma_px * max_sigma_px;
  for (int y = 0; y < clean.rows; ++y) {
    for (int x = 0; x < clean.cols; ++x) {
      const double a = g2.at<float>(y, x);
      out.at<uint8_t>(y, x) = a > 0 && weighted.at<float>(y, x) <= max_var * a * a ? 255 : 0;
    }
  }
  return out;
}

// The left image of `scene` (appearance already drawn) without noise, in the grey units of its
// sensor: rendered at 16 bit with the gain scaled to match, so that quantisation does not pass
// for texture on dim frames.
cv::Mat CleanLeft(const Scene& drawn, uint64_t seed, int frame_index) {
  Scene clean = drawn;
  const double scale = 65535.0 / drawn.sensor.MaxGreyValue();
  clean.sensor.noise = false;
  clean.sensor.bit_depth = 16;
  clean.sensor.system_gain_dn_per_e *= scale;
  const RenderedFrame frame = RenderStereoFrame(clean, seed, frame_index);
  cv::Mat out;
  frame.left.convertTo(out, CV_32F, 1.0 / scale);
  return out;
}

struct BoundCase {
  int window_px;
  double max_sigma_px;
};
constexpr BoundCase kBoundCases[] = {{9, 0.1}, {9, 0.3}, {25, 0.1}, {25, 0.3}};
constexpr int kBoundCaseCount = sizeof(kBoundCases) / sizeof(kBoundCases[0]);
bool g_bound = false;
bool g_fixed_appearance = false;  // --fixed-appearance: the base scene's own look, no draw
// --window-check: the window check on each frame's depth stage as if no face had been found,
// with and without the pockets' edges: a pallet is there, so a placement cleared by the edges
// alone (verdict ok with them, "cannot tell" without) would be a wrong no_pallet.
bool g_window_check = false;

struct Summary {
  int frames = 0, found = 0, face_pixels = 0, valid_pixels = 0;
  double worst_part = 100, sum_err2 = 0, sum_err = 0, worst_rms = 0, worst_bias = 0;
  double worst_pocket = 0;
  int parts_below_90 = 0;
  std::string worst_part_frame;
  std::vector<Eigen::Vector3d> errors_mm;
  std::vector<double> yaw_errors_deg;
  std::vector<std::string> statuses;
  int check_cannot_tell = 0, check_ok_both = 0, check_cleared_by_edges = 0;
  int bound_set[kBoundCaseCount] = {};
  int bound_face = 0;
  double bound_worst_part[kBoundCaseCount] = {100, 100, 100, 100};
};

int Run(PalletSide side, int frames, uint64_t seed, bool locate, const std::string& scene_path,
        bool verbose, const LocalizerOptions& options) {
  const std::string dir = std::string(PALLET_SOURCE_DIR) + "/scenes";
  const std::string base =
      scene_path.empty()
          ? std::string(side == PalletSide::kShort ? "short" : "long") + "_nominal.yaml"
          : scene_path;
  std::mt19937_64 rng(seed * 7919 + (side == PalletSide::kLong));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Summary s;
  const Eigen::Vector3d nominal = DefaultExpectedFaceCenter(EnvelopeOptions(), side);
  std::printf("%s side, %d frames, scene %s, appearance drawn per frame\n", ToString(side), frames,
              base.c_str());
  std::printf(
      "frame  grey  sat%%  valid%%  worst_part%%          rms_px   bias_px  pocket%%  status   "
      "ex_mm   ey_mm   ez_mm  eyaw_deg  appearance\n");
  for (int i = 0; i < frames; ++i) {
    char text[512];
    const Eigen::Vector3d offset_mm(25 * u(rng), 20 * u(rng), 20 * u(rng));
    const double yaw = 3 * u(rng);
    std::snprintf(text, sizeof(text),
                  g_fixed_appearance ? "base: %s\ntexture_seed: %llu\n"
                                     : "base: %s\nappearance: random\ntexture_seed: %llu\n"
                                       "pallet: {position_mm: [%.2f, %.2f, %.2f], yaw_deg: %.3f}\n",
                  base.c_str(), static_cast<unsigned long long>(seed * 100003 + i),
                  nominal.x() * 1000 + offset_mm.x(), nominal.y() * 1000 + offset_mm.y(),
                  nominal.z() * 1000 + offset_mm.z(), yaw);
    const Scene scene = ParseScene(text, "appearance.yaml", dir);
    const RenderedFrame frame = RenderStereoFrame(scene, seed * 1000 + i);
    const StereoMatcher matcher(frame.rig, options.stereo);
    const StereoResult r = matcher.Run(frame.left, frame.right, side, nominal);
    ++s.frames;
    if (!g_dump_dir.empty() && r.ok) {
      // The window of the left image beside the valid pixels (white), for a look.
      const std::string name = g_dump_dir + "/" + ToString(side) + "_" + std::to_string(i);
      cv::Mat left8, valid8;
      frame.left(r.window.roi_px)
          .convertTo(left8, CV_8U, frame.left.depth() == CV_16U ? 1 / 257.0 : 1);
      cv::normalize(left8, left8, 0, 255, cv::NORM_MINMAX);
      cv::imwrite(name + "_left.png", left8);
      // Valid pixels: green measured, blue plane-completed, red off the truth by over 0.5 px.
      cv::Mat valid(r.disparity.valid.size(), CV_8UC3, cv::Scalar::all(0));
      for (int y = 0; y < valid.rows; ++y) {
        for (int x = 0; x < valid.cols; ++x) {
          if (!r.disparity.valid.at<uint8_t>(y, x)) continue;
          const float d = r.disparity.disparity_px.at<float>(y, x);
          const float truth =
              frame.truth_disparity_px.at<float>(y + r.window.roi_px.y, x + r.window.roi_px.x);
          const bool wrong = !(std::abs(d - truth) <= 0.5);
          const bool completed =
              !r.disparity.completed.empty() && r.disparity.completed.at<uint8_t>(y, x);
          valid.at<cv::Vec3b>(y, x) = wrong       ? cv::Vec3b(0, 0, 255)
                                      : completed ? cv::Vec3b(255, 128, 0)
                                                  : cv::Vec3b(0, 200, 0);
        }
      }
      cv::imwrite(name + "_valid.png", valid);
    }
    FrameRow row;
    std::string bound_text;
    if (r.ok) {
      const FaceParts fp = LabelParts(frame, r.window.roi_px);
      row = Measure(frame, r, fp);
      if (g_bound) {
        const Scene drawn = DrawAppearance(scene);
        const cv::Mat clean = CleanLeft(drawn, seed * 1000 + i, 0);
        bound_text = "       bound (window px / 1-sigma px: share, worst part):";
        for (int c = 0; c < kBoundCaseCount; ++c) {
          const cv::Mat m = MeasurableMask(clean, drawn.sensor, fp.face_mask,
                                           kBoundCases[c].window_px, kBoundCases[c].max_sigma_px);
          const PartShares b = SharesByPart(frame, r.window.roi_px, fp,
                                            [&](int x, int y) { return m.at<uint8_t>(y, x) != 0; });
          s.bound_set[c] += b.set_pixels;
          s.bound_worst_part[c] = std::min(s.bound_worst_part[c], b.worst_part);
          if (c == 0) s.bound_face += b.face_pixels;
          char t[96];
          std::snprintf(t, sizeof(t), "  %d/%.1f: %.1f%%, %.1f%% %s", kBoundCases[c].window_px,
                        kBoundCases[c].max_sigma_px, b.overall, b.worst_part,
                        b.worst_part_name.c_str());
          bound_text += t;
        }
      }
    }
    std::string status = r.ok ? "-" : "stereo_bad_input";
    Eigen::Vector3d e = Eigen::Vector3d::Constant(std::nan(""));
    double eyaw = std::nan("");
    if (locate) {
      const Localizer localizer(frame.rig, options);
      const LocalizeResult lr = localizer.Localize(frame.left, frame.right, side, nominal);
      status = ToString(lr.status);
      if (lr.status == Status::kFound && !lr.pallets.empty()) {
        ++s.found;
        const PalletEstimate& p = lr.pallets[0];
        e = (p.camera_from_pallet.translation() - frame.camera_from_pallet.translation()) * 1000;
        eyaw =
            p.angles.yaw_deg - YawPitchRollFromRotation(frame.camera_from_pallet.linear()).yaw_deg;
        s.errors_mm.push_back(e);
        s.yaw_errors_deg.push_back(eyaw);
      } else if (verbose) {
        std::printf("       %s: %s\n", status.c_str(), lr.message.c_str());
        if (!lr.pallets.empty()) {
          // A pose with another status: its error against the truth beside its 1-sigma.
          const PalletEstimate& p = lr.pallets[0];
          const Eigen::Vector3d pe =
              (p.camera_from_pallet.translation() - frame.camera_from_pallet.translation()) * 1000;
          const Eigen::Vector3d sigma = p.sigma_position_m * 1000;
          std::printf("       pose error x/y/z %+.3f %+.3f %+.3f mm, 1-sigma %.3f %.3f %.3f mm%s\n",
                      pe.x(), pe.y(), pe.z(), sigma.x(), sigma.y(), sigma.z(),
                      p.coarse_only ? " (coarse only)" : "");
        }
      }
      s.statuses.push_back(status);
    }
    std::printf(
        "%5d %5.1f %5.2f %7.2f %7.2f %-12s %7.3f %+9.4f %7.2f  %-8s %+7.3f %+7.3f %+7.3f "
        "%+8.4f  %s\n",
        i, row.mean_grey, row.saturated, row.valid, row.worst_part, row.worst_part_name.c_str(),
        row.rms, row.bias, row.pocket, status.c_str(), e.x(), e.y(), e.z(), eyaw,
        frame.appearance.c_str());
    if (g_window_check && r.ok) {
      const Rectification& rect = frame.rectification;
      const double to_8bit = frame.left.depth() == CV_16U ? 255.0 / 65535.0 : 1.0;
      auto check = [&](bool edges) {
        WindowCheckOptions wc = options.window_check;
        wc.use_pocket_edges = edges;
        return CheckWindow(wc, r.left_rectified, r.right_rectified, r.rows_read, to_8bit, r.window,
                           r.disparity.disparity_px, StandardEurPallet().Face(side),
                           options.envelope, Eigen::Vector2d(rect.FocalPx(), rect.FocalPx()),
                           Eigen::Vector2d(rect.CxPx(), rect.CyPx()), nominal);
      };
      const WindowCheckResult with = check(true), without = check(false);
      const bool ok_with = !with.verdict, ok_without = !without.verdict;
      s.check_ok_both += ok_with && ok_without;
      s.check_cleared_by_edges += ok_with && !ok_without;
      s.check_cannot_tell += !ok_with;
      std::printf("       window check: %s with the edges (%d of 6 seen), %s without\n",
                  (with.verdict ? ToString(*with.verdict) : "ok"), with.pocket_edges_seen,
                  (without.verdict ? ToString(*without.verdict) : "ok"));
    }
    if (!bound_text.empty()) std::printf("%s\n", bound_text.c_str());
    std::fflush(stdout);
    s.face_pixels += row.face_pixels;
    s.valid_pixels += row.valid_pixels;
    s.sum_err += row.bias * row.valid_pixels;
    s.sum_err2 += row.rms * row.rms * row.valid_pixels;
    if (row.worst_part < s.worst_part) {
      s.worst_part = row.worst_part;
      s.worst_part_frame = std::to_string(i) + " " + row.worst_part_name;
    }
    s.parts_below_90 += row.worst_part < 90.0;
    s.worst_rms = std::max(s.worst_rms, row.rms);
    s.worst_bias = std::max(s.worst_bias, std::abs(row.bias));
    s.worst_pocket = std::max(s.worst_pocket, row.pocket);
  }
  std::printf(
      "summary %s: valid %.2f%% of %d face pixels; worst part %.2f%% (frame %s); frames with a "
      "part below 90%%: %d of %d; disparity rms %.4f px, bias %+.5f px (worst frame rms %.4f, "
      "|bias| %.5f); worst pocket at face %.2f%%\n",
      ToString(side), 100.0 * s.valid_pixels / std::max(1, s.face_pixels), s.face_pixels,
      s.worst_part, s.worst_part_frame.c_str(), s.parts_below_90, s.frames,
      std::sqrt(s.sum_err2 / std::max(1, s.valid_pixels)), s.sum_err / std::max(1, s.valid_pixels),
      s.worst_rms, s.worst_bias, s.worst_pocket);
  if (g_window_check) {
    std::printf(
        "summary %s: window check as if no face were found: cannot tell or bad input %d, ok "
        "with and without the edges %d, cleared by the edges alone %d\n",
        ToString(side), s.check_cannot_tell, s.check_ok_both, s.check_cleared_by_edges);
  }
  if (g_bound) {
    std::printf("summary %s: measurable by any matcher (Cramer-Rao, noise-free gradient):",
                ToString(side));
    for (int c = 0; c < kBoundCaseCount; ++c) {
      std::printf(" window %d px, 1-sigma <= %.1f px: %.2f%% (worst part %.2f%%);",
                  kBoundCases[c].window_px, kBoundCases[c].max_sigma_px,
                  100.0 * s.bound_set[c] / std::max(1, s.bound_face), s.bound_worst_part[c]);
    }
    std::printf("\n");
  }
  if (locate) {
    Eigen::Vector3d rms = Eigen::Vector3d::Zero(), worst = Eigen::Vector3d::Zero();
    double yaw_rms = 0;
    for (size_t k = 0; k < s.errors_mm.size(); ++k) {
      rms += s.errors_mm[k].cwiseAbs2();
      worst = worst.cwiseMax(s.errors_mm[k].cwiseAbs());
      yaw_rms += s.yaw_errors_deg[k] * s.yaw_errors_deg[k];
    }
    const double n = std::max<size_t>(1, s.errors_mm.size());
    rms = (rms / n).cwiseSqrt();
    std::printf(
        "summary %s: found %d of %d; rms x/y/z %.3f/%.3f/%.3f mm, yaw %.4f deg; worst "
        "%.3f/%.3f/%.3f mm\n",
        ToString(side), s.found, s.frames, rms.x(), rms.y(), rms.z(), std::sqrt(yaw_rms / n),
        worst.x(), worst.y(), worst.z());
  }
  std::printf("\n");
  return 0;
}

// --frame DIR: the localizer with these options on a frame written by `pallet render` or by
// scripts/blender_crosscheck.sh (images, rig and truth.json's pose; no truth maps needed).
int LocateFrame(const std::string& dir, PalletSide side, const LocalizerOptions& options) {
  const RenderedFrame frame = ReadRenderedFrame(dir);
  const Localizer localizer(frame.rig, options);
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, side,
                                              DefaultExpectedFaceCenter(EnvelopeOptions(), side));
  std::printf("%s: %s: %s\n", dir.c_str(), ToString(r.status), r.message.c_str());
  if (!r.pallets.empty() && frame.pallet_present) {
    const Eigen::Vector3d e =
        (r.pallets[0].camera_from_pallet.translation() - frame.camera_from_pallet.translation()) *
        1000;
    std::printf("  error x %+.3f y %+.3f z %+.3f mm\n", e.x(), e.y(), e.z());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string side_text = "both", scene;
  int frames = 20;
  uint64_t seed = 1;
  bool locate = false, verbose = false;
  LocalizerOptions options;
  std::string frame_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return bench::FlagValue(argc, argv, &i); };
    if (a == "--side") {
      side_text = next();
    } else if (a == "--frames") {
      frames = std::atoi(next().c_str());
    } else if (a == "--seed") {
      seed = std::strtoull(next().c_str(), nullptr, 10);
    } else if (a == "--scene") {
      scene = next();
    } else if (a == "--locate") {
      locate = true;
    } else if (a == "--frame") {
      frame_dir = next();
    } else if (a == "--dump") {
      g_dump_dir = next();
    } else if (a == "--fixed-appearance") {
      g_fixed_appearance = true;
    } else if (a == "--window-check") {
      g_window_check = true;
    } else if (a == "--bound") {
      g_bound = true;
    } else if (a == "--verbose") {
      verbose = true;
    } else if (a == "--min-texture") {  // experiments with the matcher's settings
      options.stereo.disparity.gradient_sad.min_texture_sobel_per_px = std::atof(next().c_str());
    } else if (a == "--uniqueness") {
      options.stereo.disparity.uniqueness_ratio_percent = std::atoi(next().c_str());
    } else if (a == "--min-zncc") {
      options.stereo.disparity.min_zncc = std::atof(next().c_str());
    } else if (a == "--zncc-only") {
      options.stereo.disparity.noise_consistent_validation = false;
    } else if (a == "--coarse") {
      options.stereo.disparity.coarse_levels = std::atoi(next().c_str());
    } else if (a == "--coarse-agreement-px") {
      options.stereo.disparity.coarse_agreement_px = std::atof(next().c_str());
    } else if (a == "--completion") {  // the depth stage's plane completion (off by default)
      options.stereo.disparity.completion.enabled = true;
    } else if (a == "--fill-px") {
      options.stereo.disparity.completion.max_fill_distance_px = std::atof(next().c_str());
    } else if (a == "--grey-to-noise") {
      options.stereo.disparity.completion.min_grey_to_noise = std::atof(next().c_str());
    } else if (a == "--edge-sigmas") {
      options.stereo.disparity.completion.edge_noise_sigmas = std::atof(next().c_str());
    } else if (a == "--grow") {
      options.stereo.disparity.grow_iterations = std::atoi(next().c_str());
    } else if (a == "--block") {
      options.stereo.disparity.block_size_px = std::atoi(next().c_str());
    } else {
      std::fprintf(stderr,
                   "usage: appearance_table [--side short|long|both] [--frames N] [--seed S] "
                   "[--locate] [--scene SCENE.yaml] [--verbose] [--min-texture X] "
                   "[--uniqueness PERCENT] [--min-zncc X] [--block PX] [--coarse LEVELS] "
                   "[--zncc-only] [--grow ITERATIONS] [--completion] [--fill-px PX] "
                   "[--grey-to-noise X] [--edge-sigmas X] [--dump DIR] [--bound] "
                   "[--fixed-appearance] [--window-check]\n");
      return 2;
    }
  }
  if (frames < 1 || (side_text != "short" && side_text != "long" && side_text != "both")) {
    std::fprintf(stderr, "--frames must be positive and --side short, long or both\n");
    return 2;
  }
  if (!frame_dir.empty()) {
    return LocateFrame(frame_dir, side_text == "long" ? PalletSide::kLong : PalletSide::kShort,
                       options);
  }
  if (side_text != "long") Run(PalletSide::kShort, frames, seed, locate, scene, verbose, options);
  if (side_text != "short") Run(PalletSide::kLong, frames, seed, locate, scene, verbose, options);
  return 0;
}
