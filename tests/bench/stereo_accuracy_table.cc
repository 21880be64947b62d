// Accuracy of the depth stage on rendered frames: for a sweep of face depths whose disparities'
// fractional parts cover [0, 1), the share of valid face pixels, the share within 1 px of the
// truth, the per-pixel error RMS and mean (bias) over the face, and the share of pocket pixels
// that get a depth within 30 mm of the face. Face: truth-labelled face pixels whose 3x3
// neighbourhood is all face; pockets: pixels more than 2 px inside the pockets' image rectangles
// (the pixels nearer the edge mix face and void through the lens blur and the pixel's area)
// whose truth is more than 30 mm behind the face: the void, not the blocks' inner side faces,
// which the camera sees in perspective, from the face's depth backwards.
// Usage: stereo_accuracy_table [--no-refinement] [--matcher bm|sad|sgbm] [--match-row-step 1|2]
//                              [--coarse-levels N] [--coarse-agreement-px X]
//                              [--dump DIR]
// --dump writes each frame's disparity (TIFF, full size, NaN where invalid) and a picture of the
// pocket pixels that got the face's depth (red) and of the face pixels off by more than 1 px
// (red) or 0.3 px (yellow), both on the search window, into DIR.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/stereo/stereo_matcher.h"
#include "pallet/synth/renderer.h"

namespace {

using namespace pallet;

struct Row {
  double valid = 0, within = 0, rms = 0, bias = 0, pocket = 0;
};

// Where the pocket pixels that got the face's depth are (red), over the left image, for --dump.
cv::Mat g_pocket_leaks;
cv::Mat g_face_errors;  // face pixels off by more than 1 px (red) or 0.3 px (yellow), for --dump

Row Measure(const RenderedFrame& frame, const StereoResult& r) {
  const cv::Rect roi = r.window.roi_px;
  cv::Mat face = frame.truth_labels == static_cast<uint8_t>(SurfaceLabel::kPalletFace);
  cv::erode(face, face, cv::Mat::ones(3, 3, CV_8U));
  int n = 0, valid = 0, within = 0;
  double sum = 0, sum2 = 0;
  cv::Mat grey;
  frame.left.convertTo(grey, CV_8U, 0.5);
  cv::cvtColor(grey, g_face_errors, cv::COLOR_GRAY2BGR);
  for (int y = roi.y; y < roi.br().y; ++y) {
    for (int x = roi.x; x < roi.br().x; ++x) {
      if (!face.at<uint8_t>(y, x)) continue;
      ++n;
      const float d = r.disparity.disparity_px.at<float>(y - roi.y, x - roi.x);
      if (!std::isfinite(d)) continue;
      ++valid;
      const double e = d - frame.truth_disparity_px.at<float>(y, x);
      within += std::abs(e) < 1.0;
      if (std::abs(e) >= 0.3) {
        g_face_errors.at<cv::Vec3b>(y, x) =
            std::abs(e) >= 1.0 ? cv::Vec3b(0, 0, 255) : cv::Vec3b(0, 255, 255);
      }
      sum += e;
      sum2 += e * e;
    }
  }
  const double fb = frame.rectification.FocalPx() * frame.rectification.BaselineM();
  const double face_z = frame.camera_from_pallet.translation().z();
  int pocket = 0, at_face = 0;
  cv::cvtColor(grey, g_pocket_leaks, cv::COLOR_GRAY2BGR);
  for (const PocketTruth& p : frame.pockets) {
    const cv::Rect2d& b = p.bounding_box_px;
    for (int y = static_cast<int>(std::ceil(b.y + 2)); y < b.br().y - 2; ++y) {
      for (int x = static_cast<int>(std::ceil(b.x + 2)); x < b.br().x - 2; ++x) {
        // A pocket pixel sees the void: more than 30 mm behind the face. (The pockets' side
        // walls, the blocks' inner faces, are seen in perspective near the face's depth.)
        if (!roi.contains({x, y}) || face.at<uint8_t>(y, x) ||
            !(frame.truth_depth_m.at<float>(y, x) > face_z + 0.030)) {
          continue;
        }
        ++pocket;
        const float d = r.disparity.disparity_px.at<float>(y - roi.y, x - roi.x);
        const bool leak = std::isfinite(d) && std::abs(fb / d - face_z) < 0.030;
        at_face += leak;
        if (leak) g_pocket_leaks.at<cv::Vec3b>(y, x) = {0, 0, 255};
      }
    }
  }
  Row row;
  row.valid = 100.0 * valid / std::max(1, n);
  row.within = 100.0 * within / std::max(1, valid);
  row.rms = std::sqrt(sum2 / std::max(1, valid));
  row.bias = sum / std::max(1, valid);
  row.pocket = 100.0 * at_face / std::max(1, pocket);
  return row;
}

void Sweep(const char* base, PalletSide side, double z0_mm, int poses, double step_mm,
           const StereoOptions& options, const std::string& dump_dir) {
  std::printf("%s (%s side)\n", base, ToString(side));
  std::printf("  z_mm  truth_d_px  valid_%%  within_1px_%%  rms_px  bias_px  pocket_at_face_%%\n");
  Row worst;
  double worst_bias = 0;
  for (int i = 0; i < poses; ++i) {
    const double z = z0_mm + i * step_mm;
    char text[256];
    std::snprintf(text, sizeof(text), "base: %s\npallet: {position_mm: [%.1f, %.1f, %.2f]}\n", base,
                  5.0 * (i % 5) - 10.0, 3.0 * (i % 3) - 3.0, z);
    const Scene scene = ParseScene(text, "sweep.yaml", std::string(PALLET_SOURCE_DIR) + "/scenes");
    const RenderedFrame frame = RenderStereoFrame(scene, 100 + i);
    const StereoMatcher matcher(frame.rig, options);
    const StereoResult r = matcher.Run(frame.left, frame.right, side,
                                       DefaultExpectedFaceCenter(EnvelopeOptions(), side));
    if (!r.ok) {
      std::printf("  %.1f: %s\n", z, r.message.c_str());
      continue;
    }
    const Row row = Measure(frame, r);
    if (!dump_dir.empty()) {
      const std::string name = dump_dir + "/" + ToString(side) + "_" + std::to_string(i);
      cv::Mat disparity(frame.left.size(), CV_32F, cv::Scalar(std::nan("")));
      r.disparity.disparity_px.copyTo(disparity(r.window.roi_px));
      cv::imwrite(name + "_disparity.tiff", disparity);
      cv::imwrite(name + "_pocket_leaks.png", g_pocket_leaks(r.window.roi_px));
      cv::imwrite(name + "_face_errors.png", g_face_errors(r.window.roi_px));
    }
    const double fb = frame.rectification.FocalPx() * frame.rectification.BaselineM();
    std::printf("  %6.1f  %8.3f  %7.2f  %11.2f  %6.3f  %+7.4f  %8.2f\n", z, fb / (z / 1000),
                row.valid, row.within, row.rms, row.bias, row.pocket);
    if (i == 0 || row.valid < worst.valid) worst.valid = row.valid;
    if (i == 0 || row.within < worst.within) worst.within = row.within;
    worst.rms = std::max(worst.rms, row.rms);
    worst.pocket = std::max(worst.pocket, row.pocket);
    worst_bias = std::max(worst_bias, std::abs(row.bias));
  }
  std::printf(
      "  worst: valid %.2f%%, within 1 px %.2f%%, rms %.3f px, |bias| %.4f px, pocket %.2f%%\n\n",
      worst.valid, worst.within, worst.rms, worst_bias, worst.pocket);
}

}  // namespace

int main(int argc, char** argv) {
  StereoOptions options;
  std::string dump_dir;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--no-refinement")) {
      options.disparity.subpixel_refinement = false;
    } else if (!std::strcmp(argv[i], "--match-row-step") && i + 1 < argc) {
      options.disparity.block_matching.match_row_step = std::atoi(argv[++i]);
      options.disparity.semi_global.match_row_step =
          options.disparity.block_matching.match_row_step;
    } else if (!std::strcmp(argv[i], "--coarse-levels") && i + 1 < argc) {
      options.disparity.coarse_levels = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--coarse-agreement-px") && i + 1 < argc) {
      options.disparity.coarse_agreement_px = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc) {
      dump_dir = argv[++i];
    } else if (!std::strcmp(argv[i], "--matcher") && i + 1 < argc) {
      const std::string m = argv[++i];
      options.disparity.matcher = m == "sad"    ? DisparityOptions::Matcher::kGradientSad
                                  : m == "sgbm" ? DisparityOptions::Matcher::kSemiGlobal
                                                : DisparityOptions::Matcher::kBlockMatching;
    } else {
      std::fprintf(stderr,
                   "usage: stereo_accuracy_table [--no-refinement] [--matcher bm|sad|sgbm] "
                   "[--match-row-step 1|2] [--dump DIR]\n");
      return 2;
    }
  }
  // 84000 / z: 1 mm of depth is about 0.093 px at 950 mm; 11 mm cover a whole pixel. At 1350 mm
  // on HD1080 (f B = 168000 px mm) 1 mm is 0.092 px.
  Sweep("short_nominal.yaml", PalletSide::kShort, 950.0, 11, 1.0, options, dump_dir);
  Sweep("long_nominal.yaml", PalletSide::kLong, 1350.0, 6, 2.0, options, dump_dir);
  return 0;
}
