// The free-volume check (VolumeChecker::CheckOnBeam) against ground truth on rendered slots:
// empty ones and ones with something in the volume, half on the short side's HD720 scene (a
// volume of 800-860 x 250-500 x 1200 mm: a pallet put down short side first) and half on the long
// side's HD1080 one (1200-1280 x 250-500 x 800 mm). Drawn per frame: the rack's pose over the
// envelope (lateral +-30 mm, vertical +-20 mm, depth +-30 mm, yaw +-2 deg, roll +-0.5 deg), the
// beam's paint, the lamp (0.1-2 x) and the ceiling light (0.3-2 x), what is behind the slot (a
// wall, or the next pallet in the row behind, 150-1500 mm behind the volume) and the wall's
// material (textured concrete, or in a quarter of the frames any material).
// In an occupied slot, one of: a 50 mm cube, a box of 60-600 mm, a fallen board (22 x 100 mm,
// lying along or across the slot), a strap (50 x 3 mm) hanging down 150-400 mm from above the
// volume, a pallet standing in the slot, a neighbour's load reaching 60-200 mm into the slot;
// each of a material drawn from cardboard, wood, painted, textureless, plastic, stretch wrap,
// concrete, at an albedo of 0.1-0.8.
// Prints per kind of slot how many were free, occupied and cannot-tell (with the reasons), and
// the median time of the check.
// Usage: volume_table [--empty N] [--occupied N] [--seed S] [--block PX] [--min-measured SHARE]
//                     [--no-behind] [--no-occlusion] [--no-rim] [--no-right-view]
//                     [--follow-hint] [--verbose]
// (--follow-hint: a frame whose result has a camera hint is rendered again with the exposure
// times the hint's factor, as a camera that follows it would take the next frame, and checked
// again; its statuses then are printed beside the first ones.)
// (--no-behind, --no-occlusion, --no-rim, --no-right-view: VolumeOptions::behind_test,
// occlusion_test, rim_check, right_view_check off.)
// (--only I: frame I alone, the draws of the others made but not rendered; --write DIR: its
// frame as `pallet render` writes one, for `pallet check-volume --overlay`, and with
// --follow-hint the frame taken at its hint in DIR/after_hint; with --verbose its scene's text.
// --write without --only writes every frame I to DIR/frame_I, the same way.)
// (--block, --min-measured: the volume's depth stage's block size and the share of the volume's
// image that must be seen, for comparisons; default VolumeOptions').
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
#include "pallet/rack/volume.h"
#include "pallet/synth/renderer.h"

namespace {

using namespace pallet;

struct Tally {
  int frames = 0;
  std::map<std::string, int> status;
  std::vector<double> ms;
  std::vector<double> seen;  // seen_share of each frame
  std::vector<std::string> notes;
  int hinted = 0;                         // frames with a camera hint
  std::map<std::string, int> after_hint;  // their status on the frame taken as the hint says
};

// The statuses of a tally's frames taken again as their camera hints said.
void PrintAfterHint(const Tally& t) {
  if (t.hinted == 0) return;
  std::printf("    %d with a camera hint, after it:", t.hinted);
  for (const auto& [status, count] : t.after_hint) std::printf("  %s %d", status.c_str(), count);
  std::printf("\n");
}

const char* const kMaterials[] = {"cardboard", "wood",         "painted", "textureless",
                                  "plastic",   "stretch_wrap", "concrete"};

std::string DrawMaterial(std::mt19937_64& rng) {
  std::uniform_int_distribution<int> kind(0, 6);
  std::uniform_real_distribution<double> albedo(0.1, 0.8);
  char text[160];
  std::snprintf(text, sizeof(text), "{type: %s, albedo: %.3f}", kMaterials[kind(rng)], albedo(rng));
  return text;
}

// What stands in the slot, as scene lines (rack frame: x along the beam, y down, z into the rack
// from the face plane; the beam's top at y = 72 mm, the volume's front at z = 0).
std::string Occupant(int kind, PalletSide side, double width_mm, double height_mm, double depth_mm,
                     const std::string& rack_pose, std::mt19937_64& rng, std::string* name) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double floor = 72.0;
  // A point inside the volume, at least `m` mm inside its faces.
  auto inside = [&](double extent, double m) {
    return -extent / 2 + m + (extent - 2 * m) * unit(rng);
  };
  char text[1024];
  const std::string material = DrawMaterial(rng);
  switch (kind) {
    case 0: {  // a 50 mm cube on the floor
      *name = "cube50";
      std::snprintf(text, sizeof(text),
                    "boxes: [{name: cube, frame: rack, position_mm: [%.1f, %.1f, %.1f], yaw_deg: "
                    "%.1f, size_mm: [50, 50, 50], material: %s}]\n",
                    inside(width_mm, 60), floor - 25.0, depth_mm / 2 + inside(depth_mm, 60),
                    90 * unit(rng), material.c_str());
      break;
    }
    case 1: {  // a box
      *name = "box";
      const double w = 60 + 540 * unit(rng), h = std::min(height_mm - 20, 60 + 540 * unit(rng)),
                   d = std::min(depth_mm - 40, 60 + 540 * unit(rng));
      std::snprintf(text, sizeof(text),
                    "boxes: [{name: box, frame: rack, position_mm: [%.1f, %.1f, %.1f], yaw_deg: "
                    "%.1f, size_mm: [%.1f, %.1f, %.1f], material: %s}]\n",
                    inside(width_mm, w / 2 + 20), floor - h / 2,
                    depth_mm / 2 + inside(depth_mm, d / 2 + 20), 10 * (unit(rng) - 0.5), w, h, d,
                    material.c_str());
      break;
    }
    case 2: {  // a fallen board, along or across the slot
      *name = "board";
      const bool along = unit(rng) < 0.5;
      const double length = 600 + 400 * unit(rng);
      const double w = along ? 100 : std::min(length, width_mm - 80),
                   d = along ? std::min(length, depth_mm - 80) : 100;
      std::snprintf(text, sizeof(text),
                    "boxes: [{name: board, frame: rack, position_mm: [%.1f, %.1f, %.1f], size_mm: "
                    "[%.1f, 22, %.1f], material: %s}]\n",
                    inside(width_mm, w / 2 + 20), floor - 11.0,
                    depth_mm / 2 + inside(depth_mm, d / 2 + 20), w, d, material.c_str());
      break;
    }
    case 3: {  // a strap hanging from above the volume
      *name = "strap";
      const double length = 150 + 250 * unit(rng);
      const double top = floor - height_mm - 100;  // 100 mm above the volume
      std::snprintf(text, sizeof(text),
                    "boxes: [{name: strap, frame: rack, position_mm: [%.1f, %.1f, %.1f], yaw_deg: "
                    "%.1f, size_mm: [50, %.1f, 3], material: %s}]\n",
                    inside(width_mm, 60), top + (length + 100) / 2,
                    depth_mm / 2 + inside(depth_mm, 100), 20 * (unit(rng) - 0.5), length + 100,
                    material.c_str());
      break;
    }
    case 4: {  // a pallet in the slot
      *name = "pallet";
      std::snprintf(text, sizeof(text), "pallet: {present: true, side: %s, %s, material: %s}\n",
                    side == PalletSide::kShort ? "short" : "long", rack_pose.c_str(),
                    unit(rng) < 0.5 ? "wood" : "wood_dirty");
      break;
    }
    default: {  // a neighbour's load reaching into the slot
      *name = "neighbour_load";
      const double reach = 60 + 140 * unit(rng), w = 600;
      const double sign = unit(rng) < 0.5 ? -1 : 1;
      std::snprintf(text, sizeof(text),
                    "boxes: [{name: load, frame: rack, position_mm: [%.1f, %.1f, %.1f], size_mm: "
                    "[%.1f, %.1f, %.1f], material: %s}]\n",
                    sign * (width_mm / 2 - reach + w / 2), floor - 300.0, depth_mm / 2, w, 600.0,
                    depth_mm - 100, material.c_str());
      break;
    }
  }
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  int empty = 100, occupied = 100;
  uint64_t seed = 1;
  bool verbose = false, follow_hint = false;
  int only = -1;
  std::string write_to;
  VolumeOptions options;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--empty") && i + 1 < argc) {
      empty = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--occupied") && i + 1 < argc) {
      occupied = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--block") && i + 1 < argc) {
      options.disparity.block_size_px = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--min-measured") && i + 1 < argc) {
      options.min_measured_share = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--no-occlusion")) {
      options.occlusion_test = false;
    } else if (!std::strcmp(argv[i], "--no-rim")) {
      options.rim_check = false;
    } else if (!std::strcmp(argv[i], "--no-right-view")) {
      options.right_view_check = false;
    } else if (!std::strcmp(argv[i], "--no-behind")) {
      options.behind_test = false;
    } else if (!std::strcmp(argv[i], "--follow-hint")) {
      follow_hint = true;
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) {
      only = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--write") && i + 1 < argc) {
      write_to = argv[++i];
    } else {
      std::fprintf(
          stderr,
          "usage: volume_table [--empty N] [--occupied N] [--seed S] [--block PX] "
          "[--min-measured SHARE] [--no-behind] [--no-occlusion] [--no-rim] [--no-right-view] "
          "[--follow-hint] [--verbose] "
          "[--only I] [--write DIR]\n");
      return 2;
    }
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), share(0.0, 1.0);
  std::map<std::string, Tally> tallies;
  for (int i = 0; i < empty + occupied; ++i) {
    const bool is_empty = i < empty;
    const PalletSide side = i % 2 == 0 ? PalletSide::kShort : PalletSide::kLong;
    const bool short_side = side == PalletSide::kShort;
    const char* base = short_side ? "short_nominal.yaml" : "long_nominal.yaml";
    const double z0 = EnvelopeOptions().NominalDistanceMm(side);
    const double x = 30 * unit(rng), y = 20 * unit(rng), z = z0 + 30 * unit(rng);
    const double yaw = 2 * unit(rng), roll = 0.5 * unit(rng);
    const double albedo = 0.12 + 0.48 * share(rng), contrast = 0.03 + 0.12 * share(rng);
    const double lamp = std::exp(std::log(0.1) + (std::log(2.0) - std::log(0.1)) * share(rng));
    const double ceiling = std::exp(std::log(0.3) + (std::log(2.0) - std::log(0.3)) * share(rng));
    // (The neighbours' faces are 500 and 700 mm from the slot's centre: with the rack's yaw the
    // widest volume keeps 20 mm from them.)
    const double width = short_side ? 800 + 60 * share(rng) : 1200 + 80 * share(rng);
    const double height = 250 + 250 * share(rng);
    const double depth = short_side ? 1200 : 800;
    const bool pallet_behind = share(rng) < 0.3;
    const double behind = depth + 150 + 1350 * share(rng);
    // The wall behind: textured concrete (the back of a slot must show texture for a passive
    // camera to see through the slot; the renderer's concrete has one scale of features, drawn
    // 4-40 mm: finer than a pixel's footprint 2-4 m away it renders flat), except in a quarter of
    // the frames whose wall is drawn from all the materials (mostly flat at that distance: there
    // the right answer may be cannot_tell, and those frames are counted apart).
    const bool any_wall = share(rng) < 0.25;
    char concrete[160];
    std::snprintf(concrete, sizeof(concrete),
                  "{type: concrete, albedo: %.3f, texture_contrast: %.3f, feature_size_mm: %.2f}",
                  0.2 + 0.4 * share(rng), 0.15 + 0.25 * share(rng),
                  std::exp(std::log(4.0) + (std::log(40.0) - std::log(4.0)) * share(rng)));
    const std::string wall = any_wall ? DrawMaterial(rng) : std::string(concrete);
    char rack_pose[256];
    std::snprintf(rack_pose, sizeof(rack_pose),
                  "position_mm: [%.3f, %.3f, %.3f], yaw_deg: %.4f, roll_deg: %.4f", x, y, z, yaw,
                  roll);
    char text[2048];
    std::snprintf(text, sizeof(text),
                  "base: %s\nname: volume_%d\ntexture_seed: %d\n"
                  "rack: {%s, back: %s, back_distance_mm: %.1f, wall_material: %s, "
                  "beam_material: {type: rack_paint, albedo: %.3f, texture_contrast: %.3f}}\n"
                  "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: %.1f}, "
                  "{name: ceiling, position_mm: [0, -3000, %d], intensity: %.1f}]\n",
                  base, i, 7000 + i, rack_pose, pallet_behind ? "pallet" : "wall", behind,
                  wall.c_str(), albedo, contrast, (short_side ? 2500.0 : 5000.0) * lamp,
                  short_side ? 500 : 900, 20000.0 * ceiling);
    std::string kind = any_wall ? "empty, any wall" : "empty";
    std::string extra;
    if (!is_empty) {
      extra = Occupant((i - empty) / 2 % 6, side, width, height, depth, rack_pose, rng, &kind);
    }
    if (extra.rfind("pallet:", 0) != 0) extra = "pallet: {present: false}\n" + extra;
    if (only >= 0 && i != only) continue;  // (its draws made: the later frames stay the same)
    if (only >= 0 && verbose)
      std::printf("scene (noise seed %llu):\n%s%s",
                  static_cast<unsigned long long>(seed * 1000 + i), text, extra.c_str());
    const Scene scene = ParseScene(std::string(text) + extra, "volume.yaml",
                                   std::string(PALLET_SOURCE_DIR) + "/scenes");
    const RenderedFrame frame = RenderStereoFrame(scene, seed * 1000 + i);
    // With --only, DIR itself; otherwise each frame in DIR/frame_I (one directory would keep only
    // the last frame).
    const std::string frame_dir =
        write_to.empty() || only >= 0 ? write_to : write_to + "/frame_" + std::to_string(i);
    if (!frame_dir.empty()) WriteRenderedFrame(frame, frame_dir);
    const VolumeChecker checker(frame.rig, options);
    const Eigen::Vector3d expected = NominalBeamEdgeM(side);
    const Eigen::Vector3d size(width / 1000.0, height / 1000.0, depth / 1000.0);
    checker.CheckOnBeam(frame.left, frame.right, size, expected);  // warm
    const auto start = std::chrono::steady_clock::now();
    const VolumeResult r = checker.CheckOnBeam(frame.left, frame.right, size, expected);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const std::string key = std::string(short_side ? "short " : "long ") + kind;
    Tally& t = tallies[key];
    ++t.frames;
    ++t.status[ToString(r.status)];
    t.ms.push_back(ms);
    t.seen.push_back(r.seen_share);
    const bool wrong = is_empty ? r.status != VolumeStatus::kFree : r.status == VolumeStatus::kFree;
    char line[1024];
    std::snprintf(line, sizeof(line),
                  "%s #%d: %s (seen %.3f hidden %.3f unmeasured %.3f, square %d/%d px) %.1f ms: "
                  "%s",
                  key.c_str(), i, ToString(r.status), r.seen_share, r.hidden_share,
                  r.unmeasured_share, r.largest_unseen_square_px, r.smallest_object_image_px, ms,
                  r.message.c_str());
    if (wrong) t.notes.push_back(line);
    if (verbose) {
      std::printf("%s\nvolume %.3f x %.3f x %.0f mm\n%s%s\n", line, width, height, depth, text,
                  extra.c_str());
    }
    if (follow_hint && r.camera_hint.present) {
      Scene again = scene;
      again.sensor.exposure_ms *= r.camera_hint.exposure_factor;
      const RenderedFrame next = RenderStereoFrame(again, seed * 1000 + i);
      if (!frame_dir.empty()) WriteRenderedFrame(next, frame_dir + "/after_hint");
      const VolumeResult r2 = checker.CheckOnBeam(next.left, next.right, size, expected);
      ++t.hinted;
      ++t.after_hint[ToString(r2.status)];
      if (!is_empty && r2.status == VolumeStatus::kFree) {
        t.notes.push_back(key + " #" + std::to_string(i) + " after the camera hint: free");
      }
      if (verbose) {
        std::printf("  after the camera hint (x%.6f): %s: %s\n", r.camera_hint.exposure_factor,
                    ToString(r2.status), r2.message.c_str());
      }
    }
  }
  // Every frame's line, then the totals: empty slots (textured walls; any wall) and occupied.
  std::map<std::string, Tally> totals;
  for (const auto& [key, t] : tallies) {
    std::printf("%-22s %4d frames:", key.c_str(), t.frames);
    for (const auto& [status, count] : t.status) std::printf("  %s %d", status.c_str(), count);
    std::printf("  (median seen %.2f, median %.1f ms)\n", bench::Median(t.seen),
                bench::Median(t.ms));
    PrintAfterHint(t);
    for (const std::string& note : t.notes) std::printf("    %s\n", note.c_str());
    const std::string total = key.find("any wall") != std::string::npos ? "empty, any wall"
                              : key.find("empty") != std::string::npos  ? "empty"
                                                                        : "occupied";
    Tally& sum = totals[total];
    sum.frames += t.frames;
    for (const auto& [status, count] : t.status) sum.status[status] += count;
    sum.seen.insert(sum.seen.end(), t.seen.begin(), t.seen.end());
    sum.hinted += t.hinted;
    for (const auto& [status, count] : t.after_hint) sum.after_hint[status] += count;
  }
  std::printf("\ntotals\n");
  for (const auto& [key, t] : totals) {
    std::printf("%-22s %4d frames:", key.c_str(), t.frames);
    for (const auto& [status, count] : t.status) std::printf("  %s %d", status.c_str(), count);
    std::printf("  (median seen %.2f)\n", bench::Median(t.seen));
    PrintAfterHint(t);
  }
  return 0;
}
