// Accuracy of the whole localizer against ground truth on rendered frames spread over the
// operating envelope (SPEC §4): lateral +-30 mm, vertical +-20 mm, depth +-30 mm around the
// nominal distance, yaw +-3 deg, each drawn uniformly per frame (fixed seeds), with fresh
// textures and sensor noise. Prints the detection rate, the error RMS and worst frame per axis,
// the share of errors within 2 sigma, and the median time of Localize.
// Usage: locate_accuracy_table [--side short|long|both] [--frames N] [--no-refinement] [--verbose]
//        locate_accuracy_table --scene FILE [--frames N] [--verbose]   (one scene, N noise seeds)
//        locate_accuracy_table --negatives N [--verbose]   (N variants of each negative and
//                                                           blocked-pocket scene)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "error_stats.h"
#include "pallet/locate/localizer.h"
#include "pallet/synth/renderer.h"

namespace {

using namespace pallet;

struct Errors {
  std::vector<double> x, y, z, yaw;      // mm, deg
  std::vector<double> sx, sy, sz, syaw;  // 1 sigma
  std::vector<double> ms;
  int frames = 0, found = 0;
  std::vector<std::string> failures;
};

using bench::MaxAbs;
using bench::Mean;
using bench::Median;
using bench::Rms;
using bench::Within2Sigma;

void Run(const Scene& scene, uint64_t seed, const LocalizerOptions& options, bool verbose,
         Errors* errors) {
  const RenderedFrame frame = RenderStereoFrame(scene, seed);
  const Localizer localizer(frame.rig, options);
  const auto start = std::chrono::steady_clock::now();
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, frame.side);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ++errors->frames;
  errors->ms.push_back(ms);
  const Eigen::Vector3d truth = frame.camera_from_pallet.translation() * 1000.0;
  const double truth_yaw = YawPitchRollFromRotation(frame.camera_from_pallet.linear()).yaw_deg;
  if (r.status != Status::kFound) {
    char text[512];
    std::snprintf(text, sizeof(text), "%s seed %llu at (%.1f, %.1f, %.1f) yaw %.2f: %s: %s",
                  scene.name.c_str(), static_cast<unsigned long long>(seed), truth.x(), truth.y(),
                  truth.z(), truth_yaw, ToString(r.status), r.message.c_str());
    errors->failures.push_back(text);
    if (verbose) std::printf("  %s\n", text);
    return;
  }
  ++errors->found;
  const PalletEstimate& p = r.pallets[0];
  const Eigen::Vector3d e = p.camera_from_pallet.translation() * 1000.0 - truth;
  const double e_yaw = p.angles.yaw_deg - truth_yaw;
  errors->x.push_back(e.x());
  errors->y.push_back(e.y());
  errors->z.push_back(e.z());
  errors->yaw.push_back(e_yaw);
  errors->sx.push_back(p.sigma_position_m.x() * 1000);
  errors->sy.push_back(p.sigma_position_m.y() * 1000);
  errors->sz.push_back(p.sigma_position_m.z() * 1000);
  errors->syaw.push_back(p.sigma_yaw_deg);
  if (verbose) {
    std::printf(
        "  truth (%7.2f %6.2f %7.2f) yaw %+5.2f  err x %+6.2f y %+6.2f z %+6.2f mm yaw %+6.3f  "
        "sigma %.3f %.3f %.3f %.4f  score %.2f  obs %d/%d  %.1f ms\n",
        truth.x(), truth.y(), truth.z(), truth_yaw, e.x(), e.y(), e.z(), e_yaw,
        p.sigma_position_m.x() * 1000, p.sigma_position_m.y() * 1000, p.sigma_position_m.z() * 1000,
        p.sigma_yaw_deg, p.score, p.plane_observations, p.edge_observations, ms);
    std::printf("   ");
    for (const auto& stage : r.timings.stages_ms)
      std::printf(" %s %.2f", stage.first.c_str(), stage.second);
    std::printf("  pockets blocked_share %.2f %.2f\n", p.pockets[0].blocked_share,
                p.pockets[1].blocked_share);
  }
}

void Report(const char* title, const Errors& e) {
  std::printf("%s: %d frames, found %d (%.2f%%), median Localize %.1f ms\n", title, e.frames,
              e.found, 100.0 * e.found / std::max(1, e.frames), Median(e.ms));
  std::printf("  axis       rms      mean     worst    within 2 sigma\n");
  std::printf("  x (mm)   %6.3f  %+7.3f   %7.3f   %6.1f%%\n", Rms(e.x), Mean(e.x), MaxAbs(e.x),
              Within2Sigma(e.x, e.sx));
  std::printf("  y (mm)   %6.3f  %+7.3f   %7.3f   %6.1f%%\n", Rms(e.y), Mean(e.y), MaxAbs(e.y),
              Within2Sigma(e.y, e.sy));
  std::printf("  z (mm)   %6.3f  %+7.3f   %7.3f   %6.1f%%\n", Rms(e.z), Mean(e.z), MaxAbs(e.z),
              Within2Sigma(e.z, e.sz));
  std::printf("  yaw (deg)%6.4f  %+7.4f   %7.4f   %6.1f%%\n", Rms(e.yaw), Mean(e.yaw),
              MaxAbs(e.yaw), Within2Sigma(e.yaw, e.syaw));
  for (const std::string& f : e.failures) std::printf("  not found: %s\n", f.c_str());
  std::printf("\n");
}

void Sweep(PalletSide side, int frames, const LocalizerOptions& options, bool verbose) {
  const char* base = side == PalletSide::kShort ? "short_nominal.yaml" : "long_nominal.yaml";
  const double z0 = side == PalletSide::kShort ? 950.0 : 1350.0;
  std::mt19937_64 rng(side == PalletSide::kShort ? 2024 : 4048);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Errors errors;
  for (int i = 0; i < frames; ++i) {
    const double x = 30 * unit(rng), y = 20 * unit(rng), z = z0 + 30 * unit(rng);
    const double yaw = 3 * unit(rng), pitch = 0.05 * unit(rng), roll = 0.05 * unit(rng);
    char text[512];
    std::snprintf(text, sizeof(text),
                  "base: %s\nname: sweep_%d\ntexture_seed: %d\n"
                  "pallet: {position_mm: [%.3f, %.3f, %.3f], yaw_deg: %.4f, pitch_deg: %.4f, "
                  "roll_deg: %.4f}\n",
                  base, i, 1000 + i, x, y, z, yaw, pitch, roll);
    const Scene scene = ParseScene(text, "sweep.yaml", std::string(PALLET_SOURCE_DIR) + "/scenes");
    Run(scene, 7000 + i, options, verbose, &errors);
  }
  Report(side == PalletSide::kShort ? "short side, HD720" : "long side, HD1080", errors);
}

// Scenes that must not give `found`: variants of the negative scenes (placement, textures,
// noise), each localised as the side the slot expects; and blocked pockets, which must be
// reported as pocket_blocked with the right pocket.
void Negatives(int per_scene, const LocalizerOptions& options, bool verbose) {
  struct Kind {
    const char* base;
    PalletSide side;
    Status expected;
    int blocked;  // -1 none, 0 left, 1 right
  };
  const Kind kinds[] = {
      {"short_empty_slot.yaml", PalletSide::kShort, Status::kNoPallet, -1},
      {"short_fake_face.yaml", PalletSide::kShort, Status::kNoPallet, -1},
      {"short_boxes.yaml", PalletSide::kShort, Status::kNoPallet, -1},
      {"short_wrong_side.yaml", PalletSide::kShort, Status::kNoPallet, -1},
      {"short_blocked_left.yaml", PalletSide::kShort, Status::kPocketBlocked, 0},
      {"long_blocked_right.yaml", PalletSide::kLong, Status::kPocketBlocked, 1},
  };
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::printf("negative and blocked scenes, %d variants each\n", per_scene);
  int false_found = 0, negatives = 0;
  for (const Kind& kind : kinds) {
    std::map<std::string, int> counts;
    int right = 0;
    for (int i = 0; i < per_scene; ++i) {
      const double z0 = kind.side == PalletSide::kShort ? 950.0 : 1350.0;
      // The pallet (or fake face) moves inside the envelope; the empty slot and the boxes move
      // the texture seed only (their pallet is absent).
      char text[512];
      std::snprintf(text, sizeof(text),
                    "base: %s\nname: variant_%d\ntexture_seed: %d\n"
                    "pallet: {position_mm: [%.2f, %.2f, %.2f], yaw_deg: %.3f}\n",
                    kind.base, i, 300 + i, 25 * unit(rng), 15 * unit(rng), z0 + 25 * unit(rng),
                    2.5 * unit(rng));
      const Scene scene =
          ParseScene(text, "variant.yaml", std::string(PALLET_SOURCE_DIR) + "/scenes");
      const RenderedFrame frame = RenderStereoFrame(scene, 500 + i);
      const Localizer localizer(frame.rig, options);
      const LocalizeResult r = localizer.Localize(frame.left, frame.right, kind.side);
      ++counts[ToString(r.status)];
      bool ok = r.status == kind.expected;
      if (ok && kind.blocked >= 0) {
        ok = r.pallets[0].pockets[kind.blocked].blocked &&
             !r.pallets[0].pockets[1 - kind.blocked].blocked;
      }
      right += ok;
      if (kind.expected == Status::kNoPallet) {
        ++negatives;
        false_found += r.status == Status::kFound;
      }
      if (verbose || !ok) {
        std::printf("  %s #%d: %s: %s", kind.base, i, ToString(r.status), r.message.c_str());
        if (!r.pallets.empty()) {
          const PalletEstimate& p = r.pallets[0];
          const Eigen::Vector3d t = frame.camera_from_pallet.translation() * 1000.0;
          std::printf(" (truth %.1f %.1f %.1f yaw %.2f; blocked shares %.2f %.2f)", t.x(), t.y(),
                      t.z(), YawPitchRollFromRotation(frame.camera_from_pallet.linear()).yaw_deg,
                      p.pockets[0].blocked_share, p.pockets[1].blocked_share);
        }
        std::printf("\n");
      }
    }
    std::printf("  %-26s expected %-15s right %d of %d  (", kind.base, ToString(kind.expected),
                right, per_scene);
    for (const auto& [status, n] : counts) std::printf(" %s %d", status.c_str(), n);
    std::printf(" )\n");
  }
  std::printf("  found on negative scenes: %d of %d\n\n", false_found, negatives);
}

}  // namespace

int main(int argc, char** argv) {
  LocalizerOptions options;
  std::string side = "both", scene_path;
  int frames = -1;
  bool verbose = false;
  int negatives = 0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--no-refinement")) {
      options.refinement.enabled = false;
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else if (!std::strcmp(argv[i], "--side") && i + 1 < argc) {
      side = argv[++i];
    } else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
      frames = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--negatives") && i + 1 < argc) {
      negatives = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) {
      scene_path = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: locate_accuracy_table [--side short|long|both] [--frames N] "
                   "[--no-refinement] [--verbose]\n"
                   "       locate_accuracy_table --scene FILE [--frames N] [--verbose]\n"
                   "       locate_accuracy_table --negatives N [--verbose]\n");
      return 2;
    }
  }
  if (negatives > 0) {
    Negatives(negatives, options, verbose);
    return 0;
  }
  if (!scene_path.empty()) {
    const Scene scene = LoadScene(scene_path);
    Errors errors;
    for (int i = 0; i < (frames > 0 ? frames : 1); ++i)
      Run(scene, 1 + i, options, verbose, &errors);
    Report(scene.name.c_str(), errors);
    return 0;
  }
  if (side == "short" || side == "both")
    Sweep(PalletSide::kShort, frames > 0 ? frames : 200, options, verbose);
  if (side == "long" || side == "both")
    Sweep(PalletSide::kLong, frames > 0 ? frames : 200, options, verbose);
  return 0;
}
