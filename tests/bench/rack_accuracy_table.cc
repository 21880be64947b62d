// Accuracy of the rack's front beam (BeamLocator) against ground truth on rendered empty slots
// spread over the envelope: the rack lateral +-30 mm, vertical +-20 mm, depth +-30 mm around
// the nominal slot, yaw +-2 deg, roll +-0.5 deg, the beam's depth 40-60 mm (the locator assumes
// 50) and its paint drawn per frame (albedo 0.12-0.6, texture contrast 0.03-0.15, feature size
// 1.5-6 mm), half the frames on the short
// side's HD720 scene and half on the long side's HD1080 one. Prints the share found, the error
// RMS, mean and worst of the edge's height and depth and of the yaw, the share within 2 sigma,
// and the median time of Locate.
// With --lights the truck lamp and the ceiling light are drawn too (0.1-2 and 0.3-2 times).
// With --bay-clearance-mm MIN,MAX the bay is as wide as the side's face and a clearance drawn
// in [MIN, MAX] (the uprights in view), the uprights 80-120 mm wide with their own paint, the
// neighbours' pallets in the next bays (one bay and one upright away), and
// BeamOptions::find_uprights on: the
// table adds the uprights' inner edges along the beam (BeamResult::uprights) and the free width
// against the truth (the bay's width); --upright-min-step and --upright-strip set
// BeamOptions::upright_min_step_grey and upright_strip_px.
// With --noise-draws K the frames listed by --only (their indices) are each rendered K times with
// other sensor noise alone: the spread of the errors against the mean 1-sigma (what the noise
// does, against what the fit's covariance says). --plane-sigma-scale sets
// BeamOptions::plane_sigma_scale, --plane-sigma-linear the plane's covariance as the fit gives it
// (plane_sigma_over_agreement off, the scale 1),
// --front-edge-max-face-start BeamOptions::front_edge_max_face_start_px (-10: the face's start
// not used). --verbose prints each frame's errors, 1-sigma, where the face's texture started
// below the outline and whether the outline was taken for the top's front edge.
// Usage: rack_accuracy_table [--frames N] [--seed S] [--lights] [--verbose]
//                            [--only I,J,... [--noise-draws K]] [--plane-sigma-scale S]
//                            [--plane-sigma-linear] [--front-edge-max-face-start PX]
//        rack_accuracy_table --scene FILE [--verbose]   (one scene, its own expected edge)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "error_stats.h"
#include "pallet/rack/beam.h"
#include "pallet/synth/renderer.h"

namespace {

using namespace pallet;

struct Errors {
  std::vector<double> y, z, yaw;     // mm, deg
  std::vector<double> sy, sz, syaw;  // 1 sigma
  // The uprights' inner edges along the beam (left and right together) and the free width, mm.
  std::vector<double> upright, width, s_upright, s_width;
  int uprights_looked = 0, uprights_found = 0, widths_found = 0;
  std::vector<double> ms, uprights_ms;
  int frames = 0, found = 0;
  std::vector<std::string> failures;
};

using bench::MaxAbs;
using bench::Mean;
using bench::Median;
using bench::Rms;
using bench::Within2Sigma;

void Run(const Scene& scene, uint64_t seed, bool verbose, const BeamOptions& base, bool uprights,
         Errors* errors) {
  const RenderedFrame frame = RenderStereoFrame(scene, seed);
  BeamOptions options = base;
  options.expected_edge_m = NominalBeamEdgeM(frame.side);
  const BeamLocator locator(frame.rig, options);
  locator.Locate(frame.left, frame.right);  // warm
  const auto start = std::chrono::steady_clock::now();
  const BeamResult r = locator.Locate(frame.left, frame.right);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ++errors->frames;
  errors->ms.push_back(ms);
  for (const auto& stage : r.timings.stages_ms) {
    if (stage.first == "beam_uprights") errors->uprights_ms.push_back(stage.second);
  }
  // The truth at the found edge's x: the true edge's point with the same camera x.
  const Pose& beam = frame.camera_from_beam;
  const Eigen::Vector3d axis = beam.linear().col(0);
  const Eigen::Vector3d truth =
      beam.translation() +
      axis * ((options.expected_edge_m.x() - beam.translation().x()) / axis.x());
  const double truth_yaw = YawPitchRollFromRotation(beam.linear()).yaw_deg;
  if (r.status != Status::kFound) {
    char text[768];
    std::snprintf(text, sizeof(text), "%s seed %llu edge at (%.1f, %.1f, %.1f) yaw %.2f: %s: %s",
                  scene.name.c_str(), static_cast<unsigned long long>(seed), truth.x() * 1e3,
                  truth.y() * 1e3, truth.z() * 1e3, truth_yaw, ToString(r.status),
                  r.message.c_str());
    errors->failures.push_back(text);
    if (verbose) std::printf("  %s\n", text);
    return;
  }
  ++errors->found;
  const Eigen::Vector3d e = (r.edge_m - truth) * 1000.0;
  const double e_yaw = r.angles.yaw_deg - truth_yaw;
  errors->y.push_back(e.y());
  errors->z.push_back(e.z());
  errors->yaw.push_back(e_yaw);
  errors->sy.push_back(r.height_sigma_mm);
  errors->sz.push_back(r.depth_sigma_mm);
  errors->syaw.push_back(r.yaw_sigma_deg);
  if (uprights) {
    // The true inner faces at the rack's x = -+ bay / 2, in the found frame's x (its origin at
    // the expected edge's x).
    const double t = (options.expected_edge_m.x() - beam.translation().x()) / axis.x();
    for (int s = 0; s < 2; ++s) {
      ++errors->uprights_looked;
      const UprightEdge& u = r.uprights[s];
      const double truth_x = (s == 0 ? -0.5 : 0.5) * frame.bay_width_m - t;
      if (u.found) {
        ++errors->uprights_found;
        errors->upright.push_back((u.x_m - truth_x) * 1000.0);
        errors->s_upright.push_back(u.x_sigma_mm);
      }
      if (verbose) {
        std::printf("  %s upright %s: %s err %+.2f mm sigma %.2f behind %.1f mm %s\n",
                    scene.name.c_str(), s == 0 ? "left" : "right", u.found ? "found" : "not found",
                    (u.x_m - truth_x) * 1000.0, u.x_sigma_mm, u.depth_behind_face_mm,
                    u.message.c_str());
      }
    }
    if (std::isfinite(r.free_width_m)) {
      ++errors->widths_found;
      errors->width.push_back((r.free_width_m - frame.bay_width_m) * 1000.0);
      errors->s_width.push_back(r.free_width_sigma_mm);
    }
  }
  if (verbose) {
    std::printf(
        "  %s: truth (%7.2f %6.2f %7.2f) yaw %+5.2f  err y %+6.2f z %+6.2f mm yaw %+6.3f  "
        "sigma %.3f %.3f %.4f  face %.2f zncc %.3f edge %d/%d  start %+.2f front %d  %.1f ms\n",
        scene.name.c_str(), truth.x() * 1e3, truth.y() * 1e3, truth.z() * 1e3, truth_yaw, e.y(),
        e.z(), e_yaw, r.height_sigma_mm, r.depth_sigma_mm, r.yaw_sigma_deg, r.face_share,
        r.band_zncc, r.edge_columns, r.window_columns, r.face_start_px, r.front_edge_seen ? 1 : 0,
        ms);
  }
}

// One scene under `draws` noise seeds: per axis the errors' mean and spread and the mean 1-sigma.
void RunDraws(const Scene& scene, uint64_t seed, int draws, const BeamOptions& base) {
  Errors e;
  for (int k = 0; k < draws; ++k) {
    Run(scene, seed * 1000 + static_cast<uint64_t>(k), false, base, false, &e);
  }
  auto spread = [](const std::vector<double>& v) {
    const double m = Mean(v);
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / std::max<size_t>(1, v.size() - 1));
  };
  if (e.found < 2) {
    std::printf("  %s: found in %d of %d draws\n", scene.name.c_str(), e.found, e.frames);
    return;
  }
  std::printf(
      "  %s: found %d of %d draws; height mean %+.2f spread %.2f sigma %.2f mm (x%.2f); depth "
      "mean %+.2f spread %.2f sigma %.2f mm (x%.2f); yaw mean %+.3f spread %.3f sigma %.3f deg "
      "(x%.2f)\n",
      scene.name.c_str(), e.found, e.frames, Mean(e.y), spread(e.y), Mean(e.sy),
      spread(e.y) / Mean(e.sy), Mean(e.z), spread(e.z), Mean(e.sz), spread(e.z) / Mean(e.sz),
      Mean(e.yaw), spread(e.yaw), Mean(e.syaw), spread(e.yaw) / Mean(e.syaw));
}

void Report(const char* title, const Errors& e) {
  std::printf("%s: %d frames, found %d (%.2f%%), median Locate %.1f ms\n", title, e.frames, e.found,
              100.0 * e.found / std::max(1, e.frames), Median(e.ms));
  std::printf("  axis          rms      mean     worst    within 2 sigma\n");
  std::printf("  height (mm)  %6.3f  %+7.3f   %7.3f   %6.1f%%\n", Rms(e.y), Mean(e.y), MaxAbs(e.y),
              Within2Sigma(e.y, e.sy));
  std::printf("  depth (mm)   %6.3f  %+7.3f   %7.3f   %6.1f%%\n", Rms(e.z), Mean(e.z), MaxAbs(e.z),
              Within2Sigma(e.z, e.sz));
  std::printf("  yaw (deg)    %6.4f  %+7.4f   %7.4f   %6.1f%%\n", Rms(e.yaw), Mean(e.yaw),
              MaxAbs(e.yaw), Within2Sigma(e.yaw, e.syaw));
  if (e.uprights_looked > 0) {
    std::printf(
        "  uprights found %d of %d, free width %d of %d frames, median uprights' stage %.1f ms\n",
        e.uprights_found, e.uprights_looked, e.widths_found, e.uprights_looked / 2,
        Median(e.uprights_ms));
    std::printf("  upright (mm)  %6.3f  %+7.3f   %7.3f   %6.1f%%\n", Rms(e.upright),
                Mean(e.upright), MaxAbs(e.upright), Within2Sigma(e.upright, e.s_upright));
    std::printf("  width (mm)    %6.3f  %+7.3f   %7.3f   %6.1f%%\n", Rms(e.width), Mean(e.width),
                MaxAbs(e.width), Within2Sigma(e.width, e.s_width));
  }
  for (const std::string& f : e.failures) std::printf("  not found: %s\n", f.c_str());
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 100;
  uint64_t seed = 1;
  bool verbose = false;
  bool draw_lights = false;
  std::string scene_path;
  std::set<int> only;
  int noise_draws = 0;
  double bay_min_mm = 0, bay_max_mm = 0;
  bool plain_uprights = false;
  BeamOptions beam_options;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
      frames = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else if (!std::strcmp(argv[i], "--lights")) {
      draw_lights = true;
    } else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) {
      scene_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) {
      std::stringstream list(argv[++i]);
      std::string item;
      while (std::getline(list, item, ',')) only.insert(std::atoi(item.c_str()));
    } else if (!std::strcmp(argv[i], "--plain-uprights")) {
      plain_uprights = true;
    } else if (!std::strcmp(argv[i], "--upright-strip") && i + 1 < argc) {
      beam_options.upright_strip_px = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--upright-min-step") && i + 1 < argc) {
      beam_options.upright_min_step_grey = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--bay-clearance-mm") && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%lf,%lf", &bay_min_mm, &bay_max_mm) != 2 ||
          !(bay_min_mm > 0 && bay_max_mm >= bay_min_mm)) {
        std::fprintf(stderr, "--bay-clearance-mm takes MIN,MAX (mm, 0 < MIN <= MAX)\n");
        return 2;
      }
    } else if (!std::strcmp(argv[i], "--noise-draws") && i + 1 < argc) {
      noise_draws = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--plane-sigma-scale") && i + 1 < argc) {
      beam_options.plane_sigma_scale = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--plane-sigma-linear")) {
      beam_options.plane_sigma_over_agreement = false;
      beam_options.plane_sigma_scale = 1.0;
    } else if (!std::strcmp(argv[i], "--front-edge-max-face-start") && i + 1 < argc) {
      beam_options.front_edge_max_face_start_px = std::atof(argv[++i]);
    } else {
      std::fprintf(
          stderr,
          "usage: rack_accuracy_table [--frames N] [--seed S] [--lights] [--verbose] "
          "[--only I,J,... [--noise-draws K]] [--plane-sigma-scale S] "
          "[--plane-sigma-linear] [--front-edge-max-face-start PX] [--bay-clearance-mm MIN,MAX] "
          "[--upright-min-step G] [--upright-strip PX] [--plain-uprights] | --scene FILE "
          "[--verbose]\n");
      return 2;
    }
  }
  if (bay_max_mm > 0) beam_options.find_uprights = true;
  if (!scene_path.empty()) {
    Errors errors;
    Run(LoadScene(scene_path), seed, verbose, beam_options, true, &errors);
    Report(scene_path.c_str(), errors);
    return 0;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), share(0.0, 1.0);
  Errors sides[2];
  for (int i = 0; i < frames; ++i) {
    const PalletSide side = i % 2 == 0 ? PalletSide::kShort : PalletSide::kLong;
    const char* base = side == PalletSide::kShort ? "short_nominal.yaml" : "long_nominal.yaml";
    const double z0 = EnvelopeOptions().NominalDistanceMm(side);
    const double x = 30 * unit(rng), y = 20 * unit(rng), z = z0 + 30 * unit(rng);
    const double yaw = 2 * unit(rng), roll = 0.5 * unit(rng);
    const double albedo = 0.12 + 0.48 * share(rng), contrast = 0.03 + 0.12 * share(rng),
                 feature = 1.5 + 4.5 * share(rng), beam_depth = 40 + 20 * share(rng);
    // With --lights, the truck lamp at 0.1-2 times its power and the ceiling light at 0.3-2
    // times (log-uniform), drawn after the rest so that the other draws stay the same.
    std::string lights;
    if (draw_lights) {
      const bool short_side = side == PalletSide::kShort;
      const double lamp = std::exp(std::log(0.1) + (std::log(2.0) - std::log(0.1)) * share(rng));
      const double ceiling = std::exp(std::log(0.3) + (std::log(2.0) - std::log(0.3)) * share(rng));
      char buffer[256];
      std::snprintf(buffer, sizeof(buffer),
                    "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: %.1f}, "
                    "{name: ceiling, position_mm: [0, -3000, %d], intensity: %.1f}]\n",
                    (short_side ? 2500.0 : 5000.0) * lamp, short_side ? 500 : 900,
                    20000.0 * ceiling);
      lights = buffer;
    }
    // With --bay-clearance-mm, a bay as wide as the side's face and the clearance (uniform), its
    // uprights 80-120 mm wide and painted as
    // the beams are (their own draw), drawn after the rest so that the other draws stay the same.
    std::string bay;
    if (bay_max_mm > 0) {
      const FaceRect& face = StandardEurPallet().Face(side).bounds;
      const double width =
          (face.x_max - face.x_min) * 1000.0 + bay_min_mm + (bay_max_mm - bay_min_mm) * share(rng);
      const double upright = 80 + 40 * share(rng);
      const double u_albedo = 0.12 + 0.48 * share(rng), u_contrast = 0.03 + 0.12 * share(rng),
                   u_feature = 1.5 + 4.5 * share(rng);
      // The slots in the uprights' faces (as the renderer's rack_random draws them).
      const double pitch = share(rng) < 0.5 ? (plain_uprights ? 0.0 : 50.0)
                                            : (plain_uprights ? 0.0 : 76.2),
                   hole_w = 8 + 6 * share(rng), hole_h = 20 + 20 * share(rng),
                   inset = 8 + 12 * share(rng);
      char buffer[512];
      std::snprintf(buffer, sizeof(buffer),
                    ", bay_width_mm: %.1f, upright_width_mm: %.1f, upright_material: {type: "
                    "rack_paint, albedo: %.3f, texture_contrast: %.3f, feature_size_mm: %.2f, "
                    "hole_pitch_mm: %.1f, hole_width_mm: %.1f, hole_height_mm: %.1f, "
                    "hole_inset_mm: %.1f}}\n"
                    "neighbours: {offsets_mm: [%.1f, %.1f]",
                    width, upright, u_albedo, u_contrast, u_feature, pitch, hole_w, hole_h, inset,
                    -(width + upright), width + upright);
      bay = buffer;
    }
    char text[1024];
    std::snprintf(text, sizeof(text),
                  "base: %s\nname: rack_%d\ntexture_seed: %d\n"
                  "pallet: {present: false}\n"
                  "rack: {position_mm: [%.3f, %.3f, %.3f], yaw_deg: %.4f, roll_deg: %.4f, "
                  "beam_depth_mm: %.1f, beam_material: {type: rack_paint, albedo: %.3f, "
                  "texture_contrast: %.3f, "
                  "feature_size_mm: %.2f}%s}\n",
                  base, i, 5000 + i, x, y, z, yaw, roll, beam_depth, albedo, contrast, feature,
                  bay.c_str());
    const Scene scene = ParseScene(std::string(text) + lights, "rack.yaml",
                                   std::string(PALLET_SOURCE_DIR) + "/scenes");
    if (!only.empty() && !only.count(i)) continue;
    if (verbose) std::printf("%s%s", text, lights.c_str());
    if (noise_draws > 0) {
      RunDraws(scene, seed * 1000 + i, noise_draws, beam_options);
      continue;
    }
    Run(scene, seed * 1000 + i, verbose, beam_options, bay_max_mm > 0,
        &sides[side == PalletSide::kShort ? 0 : 1]);
  }
  if (noise_draws > 0) return 0;
  Report("short side's slot, HD720", sides[0]);
  Report("long side's slot, HD1080", sides[1]);
  return 0;
}
