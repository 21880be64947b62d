// Faulty frames with a pallet in front of the camera (issue 16): every frame places a pallet
// within the envelope and draws one fault: left and right swapped, one image given twice, a dead
// right camera (black, white or noise), the right image shifted vertically by 0.5-3 px, the rig's
// baseline in the wrong unit (x1000 or /1000), the pallet 60-150 mm off the expected position,
// one image blurred, or a cable across one lens. Per frame: the fault, the status, and for a
// reported pose its error against the truth in units of its own 1-sigma. A pallet is in front of
// the camera in every frame, so `no_pallet` is always wrong, and so is a pose more than 3 sigma
// off. A summary of the statuses per fault closes the table.
// Usage: fault_table [--frames N] [--seed S] [--side short|long|both] [--appearance] [--verbose]
//                    [--completion] [--write DIR]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "pallet/locate/localizer.h"
#include "pallet/synth/renderer.h"

#include "bench_args.h"

namespace {

using namespace pallet;

const char* const kFaults[] = {"swapped",    "duplicated", "dead_black", "dead_white", "dead_noise",
                               "row_offset", "baseline",   "pallet_off", "blur",       "cable"};
constexpr int kFaultCount = sizeof(kFaults) / sizeof(kFaults[0]);

struct Row {
  std::string fault, parameter, status, message;
  bool pose = false;
  double worst_sigmas = 0.0;  // the largest |error| / sigma over x, y, z
};

}  // namespace

int main(int argc, char** argv) {
  int frames = 100;
  uint64_t seed = 1;
  std::string side_text = "both";
  bool appearance = false, verbose = false, completion = false;
  std::string write_dir;  // --write DIR: each faulty frame as `pallet render` writes one
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return bench::FlagValue(argc, argv, &i); };
    if (a == "--frames") {
      frames = std::atoi(next().c_str());
    } else if (a == "--seed") {
      seed = std::strtoull(next().c_str(), nullptr, 10);
    } else if (a == "--side") {
      side_text = next();
    } else if (a == "--appearance") {
      appearance = true;
    } else if (a == "--write") {
      write_dir = next();
    } else if (a == "--verbose") {
      verbose = true;
    } else if (a == "--completion") {  // the depth stage's plane completion (off by default)
      completion = true;
    } else {
      std::fprintf(stderr,
                   "usage: fault_table [--frames N] [--seed S] [--side short|long|both] "
                   "[--appearance] [--verbose] [--completion] [--write DIR]\n");
      return 2;
    }
  }
  if (frames < 1 || (side_text != "short" && side_text != "long" && side_text != "both")) {
    std::fprintf(stderr, "--frames must be positive and --side short, long or both\n");
    return 2;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), unit(0.0, 1.0);
  const std::string scenes = std::string(PALLET_SOURCE_DIR) + "/scenes";
  LocalizerOptions options;
  options.stereo.disparity.completion.enabled = completion;
  std::vector<Row> rows;
  std::printf(
      "frame side   fault       parameter          status            worst_err/sigma  "
      "message\n");
  for (int i = 0; i < frames; ++i) {
    const PalletSide side = side_text == "both"
                                ? (i % 2 ? PalletSide::kLong : PalletSide::kShort)
                                : (side_text == "long" ? PalletSide::kLong : PalletSide::kShort);
    const Eigen::Vector3d nominal = DefaultExpectedFaceCenter(EnvelopeOptions(), side);
    const int fault = static_cast<int>(unit(rng) * kFaultCount) % kFaultCount;
    Row row;
    row.fault = kFaults[fault];
    char text[160];
    // The placement: within the envelope, or for pallet_off 60-150 mm off along one axis.
    Eigen::Vector3d offset_mm(25 * u(rng), 20 * u(rng), 20 * u(rng));
    std::string rack;
    if (row.fault == "pallet_off") {
      // Across the slot, the pallet alone moves; up, down or in depth the truck is off the slot,
      // so the rack moves with the pallet (a pallet stands on its beam).
      const int axis = static_cast<int>(unit(rng) * 3) % 3;
      offset_mm[axis] = (u(rng) < 0 ? -1 : 1) * (60 + 90 * unit(rng));
      std::snprintf(text, sizeof(text), "%c %+.0f mm", "xyz"[axis], offset_mm[axis]);
      row.parameter = text;
      if (axis > 0) {
        Eigen::Vector3d at = nominal * 1000;
        at[axis] += offset_mm[axis];
        std::snprintf(text, sizeof(text), "rack: {position_mm: [%.2f, %.2f, %.2f]}\n", at.x(),
                      at.y(), at.z());
        rack = text;
      }
    }
    const double yaw = 3 * u(rng);
    char scene_text[512];
    std::snprintf(scene_text, sizeof(scene_text),
                  "base: %s/%s_nominal.yaml\n%stexture_seed: %llu\n"
                  "pallet: {position_mm: [%.2f, %.2f, %.2f], yaw_deg: %.3f}\n%s",
                  scenes.c_str(), ToString(side), appearance ? "appearance: random\n" : "",
                  static_cast<unsigned long long>(seed * 7919 + i),
                  nominal.x() * 1000 + offset_mm.x(), nominal.y() * 1000 + offset_mm.y(),
                  nominal.z() * 1000 + offset_mm.z(), yaw, rack.c_str());
    const Scene scene = ParseScene(scene_text, "fault.yaml", scenes);
    const RenderedFrame frame = RenderStereoFrame(scene, seed * 1000 + i);
    cv::Mat left = frame.left.clone(), right = frame.right.clone();
    StereoRig rig = frame.rig;
    const double full = left.depth() == CV_16U ? 65535.0 : 255.0;
    if (row.fault == "swapped") {
      std::swap(left, right);
    } else if (row.fault == "duplicated") {
      right = left.clone();
    } else if (row.fault == "dead_black") {
      right.setTo(0);
    } else if (row.fault == "dead_white") {
      right.setTo(full);
    } else if (row.fault == "dead_noise") {
      cv::randu(right, 0, full);
    } else if (row.fault == "row_offset") {
      const double dy = (u(rng) < 0 ? -1 : 1) * (0.5 + 2.5 * unit(rng));
      const cv::Matx23d shift(1, 0, 0, 0, 1, dy);
      cv::warpAffine(frame.right, right, shift, right.size(), cv::INTER_LINEAR,
                     cv::BORDER_REPLICATE);
      std::snprintf(text, sizeof(text), "%+.2f px", dy);
      row.parameter = text;
    } else if (row.fault == "baseline") {
      const double factor = u(rng) < 0 ? 1000.0 : 0.001;
      rig.T *= factor;
      std::snprintf(text, sizeof(text), "x%g", factor);
      row.parameter = text;
    } else if (row.fault == "blur") {
      const double sigma = 1.0 + 3.0 * unit(rng);
      cv::Mat& image = u(rng) < 0 ? left : right;
      cv::GaussianBlur(image, image, cv::Size(), sigma);
      std::snprintf(text, sizeof(text), "%s sigma %.1f px", &image == &left ? "left" : "right",
                    sigma);
      row.parameter = text;
    } else if (row.fault == "cable") {
      // A dark band across one lens, through the middle of the image at a random slant.
      const bool on_left = u(rng) < 0;
      cv::Mat& image = on_left ? left : right;
      const int thickness = static_cast<int>(image.cols * (0.02 + 0.04 * unit(rng)));
      const cv::Point a(0, static_cast<int>(image.rows * (0.3 + 0.4 * unit(rng))));
      const cv::Point b(image.cols - 1, static_cast<int>(image.rows * (0.3 + 0.4 * unit(rng))));
      cv::line(image, a, b, cv::Scalar(full * 0.05), thickness, cv::LINE_AA);
      std::snprintf(text, sizeof(text), "%s %d px", on_left ? "left" : "right", thickness);
      row.parameter = text;
    }
    if (!write_dir.empty()) {
      RenderedFrame faulty = frame;
      faulty.left = left;
      faulty.right = right;
      faulty.rig = rig;
      WriteRenderedFrame(faulty, write_dir + "/frame_" + std::to_string(i));
    }
    LocalizeResult r;
    try {
      const Localizer localizer(rig, options);
      r = localizer.Localize(left, right, side, nominal);
    } catch (const std::exception& e) {
      r.status = Status::kBadInput;
      r.message = std::string("rig rejected: ") + e.what();
    }
    row.status = ToString(r.status);
    row.message = r.message;
    if (!r.pallets.empty()) {
      const PalletEstimate& p = r.pallets[0];
      row.pose = true;
      const Eigen::Vector3d e =
          p.camera_from_pallet.translation() - frame.camera_from_pallet.translation();
      if (verbose) {
        std::printf("      error %+.2f %+.2f %+.2f mm, 1-sigma %.2f %.2f %.2f mm%s\n", e.x() * 1000,
                    e.y() * 1000, e.z() * 1000, p.sigma_position_m.x() * 1000,
                    p.sigma_position_m.y() * 1000, p.sigma_position_m.z() * 1000,
                    p.coarse_only ? " (coarse only)" : "");
      }
      for (int k = 0; k < 3; ++k) {
        row.worst_sigmas =
            std::max(row.worst_sigmas, std::abs(e[k]) / std::max(1e-9, p.sigma_position_m[k]));
      }
    }
    std::printf("%5d %-6s %-11s %-18s %-17s %15s  %s\n", i, ToString(side), row.fault.c_str(),
                row.parameter.c_str(), row.status.c_str(),
                row.pose ? std::to_string(row.worst_sigmas).substr(0, 6).c_str() : "-",
                verbose ? row.message.c_str() : row.message.substr(0, 100).c_str());
    std::fflush(stdout);
    rows.push_back(row);
  }
  // The summary: statuses per fault; no_pallet and poses beyond 3 sigma are the failures.
  std::map<std::string, std::map<std::string, int>> table;
  int no_pallet = 0, beyond = 0;
  for (const Row& row : rows) {
    ++table[row.fault][row.status];
    no_pallet += row.status == "no_pallet";
    beyond += row.pose && row.worst_sigmas > 3.0;
  }
  std::printf("\nsummary: %d frames; no_pallet %d; poses beyond 3 sigma %d\n", frames, no_pallet,
              beyond);
  for (const auto& fault : table) {
    std::printf("  %-11s", fault.first.c_str());
    for (const auto& status : fault.second) {
      std::printf(" %s %d", status.first.c_str(), status.second);
    }
    std::printf("\n");
  }
  return no_pallet == 0 && beyond == 0 ? 0 : 1;
}
