// The temporal filter (PoseFilter) on still scenes (issue 19): each scene a placement drawn
// within the envelope (+-25 x +-20 x +-20 mm, yaw +-3 deg) and an appearance drawn as the
// appearance suite does, seen over --frames frames that differ only in their sensor noise
// (RenderStillFrames), then moved by 20 mm sideways (towards the envelope's centre) for 2 more
// frames. Per scene: the single frames' errors, the filtered pose's error and 1-sigma after the
// last still frame, and the frame of the moved pose at which the filter restarted. The summary:
// single-frame RMS against the filtered RMS per axis, the share of filtered errors within 2
// sigma, and the restarts.
// Usage: filter_table [--side short|long] [--scenes K] [--frames N] [--seed S]
//                     [--fixed-appearance]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pallet/locate/localizer.h"
#include "pallet/locate/pose_filter.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

#include "bench_args.h"

namespace {

using namespace pallet;

constexpr double kJumpMm = 20.0;

double YawDeg(const Pose& p) { return YawPitchRollFromRotation(p.linear()).yaw_deg; }

struct Sums {
  Eigen::Vector4d squared = Eigen::Vector4d::Zero();  // x y z mm^2, yaw deg^2
  int n = 0;
  void Add(const Eigen::Vector4d& e) {
    squared += e.cwiseProduct(e);
    ++n;
  }
  Eigen::Vector4d Rms() const {
    return n > 0 ? Eigen::Vector4d((squared / n).cwiseSqrt()) : squared;
  }
};

Eigen::Vector4d Error(const Pose& estimate, const Pose& truth) {
  const Eigen::Vector3d t = (estimate.translation() - truth.translation()) * 1000.0;
  return Eigen::Vector4d(t.x(), t.y(), t.z(), YawDeg(estimate) - YawDeg(truth));
}

}  // namespace

int main(int argc, char** argv) {
  std::string side_text = "short";
  int scenes = 20, frames = 30;
  uint64_t seed = 1;
  bool fixed_appearance = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return bench::FlagValue(argc, argv, &i); };
    if (a == "--side") {
      side_text = next();
    } else if (a == "--scenes") {
      scenes = std::atoi(next().c_str());
    } else if (a == "--frames") {
      frames = std::atoi(next().c_str());
    } else if (a == "--seed") {
      seed = std::strtoull(next().c_str(), nullptr, 10);
    } else if (a == "--fixed-appearance") {
      fixed_appearance = true;
    } else {
      std::fprintf(stderr,
                   "usage: filter_table [--side short|long] [--scenes K] [--frames N] [--seed S] "
                   "[--fixed-appearance]\n");
      return 2;
    }
  }
  if ((side_text != "short" && side_text != "long") || scenes < 1 || frames < 2) {
    std::fprintf(stderr, "filter_table: --side short|long, --scenes >= 1, --frames >= 2\n");
    return 2;
  }
  const PalletSide side = side_text == "short" ? PalletSide::kShort : PalletSide::kLong;
  const std::string dir = std::string(PALLET_SOURCE_DIR) + "/scenes";
  const std::string base = side_text + "_nominal.yaml";
  const Eigen::Vector3d nominal = DefaultExpectedFaceCenter(EnvelopeOptions(), side);
  std::mt19937_64 rng(seed * 104729 + (side == PalletSide::kLong));
  std::uniform_real_distribution<double> u(-1.0, 1.0);

  std::printf("%s side, %d still scenes of %d frames, appearance %s\n", side_text.c_str(), scenes,
              frames, fixed_appearance ? "nominal" : "drawn per scene");
  std::printf(
      "scene found  single_rms_x/y/z_mm      filtered_err_x/y/z_mm     filtered_sigma_x/y/z_mm  "
      "yaw_err_deg  restart_at  after_restart_err_mm\n");
  Sums single, filtered;
  int within = 0, axes = 0, scenes_filtered = 0;
  int single_within = 0, single_axes = 0;  // each found frame's own errors against its 1-sigma
  int restart_hist[4] = {0, 0, 0, 0};  // restarted at moved frame 1, 2, not at all, not measured
  std::unique_ptr<Localizer> localizer;
  for (int k = 0; k < scenes; ++k) {
    const Eigen::Vector3d offset_mm(25 * u(rng), 20 * u(rng), 20 * u(rng));
    const double yaw = 3 * u(rng);
    const unsigned long long texture_seed = seed * 100003 + k;
    auto scene_at = [&](double lateral_mm) {
      char text[512];
      std::snprintf(text, sizeof(text),
                    "base: %s\n%stexture_seed: %llu\n"
                    "pallet: {position_mm: [%.2f, %.2f, %.2f], yaw_deg: %.3f}\n",
                    base.c_str(), fixed_appearance ? "" : "appearance: random\n", texture_seed,
                    nominal.x() * 1000 + offset_mm.x() + lateral_mm,
                    nominal.y() * 1000 + offset_mm.y(), nominal.z() * 1000 + offset_mm.z(), yaw);
      return ParseScene(text, "filter_table.yaml", dir);
    };
    std::vector<uint64_t> seeds;
    for (int i = 0; i < frames; ++i) seeds.push_back(seed * 1000003 + k * 1009 + i);
    const std::vector<RenderedFrame> still = RenderStillFrames(scene_at(0.0), seeds);
    const double jump = offset_mm.x() > 0 ? -kJumpMm : kJumpMm;
    const std::vector<RenderedFrame> moved =
        RenderStillFrames(scene_at(jump), {seed * 7 + k * 13 + 1, seed * 7 + k * 13 + 2}, frames);
    if (!localizer) localizer = std::make_unique<Localizer>(still[0].rig);
    PoseFilter filter;
    Sums scene_single;
    int found = 0;
    FilteredPose f;
    for (const RenderedFrame& frame : still) {
      const LocalizeResult r = localizer->Localize(frame.left, frame.right, side);
      if (r.status == Status::kFound) {
        ++found;
        const Eigen::Vector4d e = Error(r.pallets[0].camera_from_pallet, frame.camera_from_pallet);
        scene_single.Add(e);
        single.Add(e);
        const PalletEstimate& p = r.pallets[0];
        for (int i = 0; i < 3; ++i) {
          single_within += std::abs(e(i)) <= 2 * p.sigma_position_m(i) * 1000.0 ? 1 : 0;
        }
        single_within += std::abs(e(3)) <= 2 * p.sigma_yaw_deg ? 1 : 0;
        single_axes += 4;
      }
      f = filter.Add(r);
    }
    const Pose& truth = still[0].camera_from_pallet;
    Eigen::Vector4d fe = Eigen::Vector4d::Constant(NAN);
    if (f.valid) {
      ++scenes_filtered;
      fe = Error(f.camera_from_pallet, truth);
      filtered.Add(fe);
      for (int i = 0; i < 3; ++i) {
        within += std::abs(fe(i)) <= 2 * f.sigma_position_m(i) * 1000.0 ? 1 : 0;
        ++axes;
      }
      within += std::abs(fe(3)) <= 2 * f.sigma_yaw_deg ? 1 : 0;
      ++axes;
    }
    int restart_at = 0;  // 1 or 2: the moved frame that restarted the filter; 0 none
    double after_mm = NAN;
    bool measured = true;
    for (int i = 0; i < 2; ++i) {
      const LocalizeResult r = localizer->Localize(moved[i].left, moved[i].right, side);
      measured = measured && r.status == Status::kFound;
      const FilteredPose g = filter.Add(r);
      if (g.restarted && restart_at == 0) restart_at = i + 1;
      if (i == 1 && g.valid) {
        after_mm = Error(g.camera_from_pallet, moved[i].camera_from_pallet).head<3>().norm();
      }
    }
    ++restart_hist[!measured ? 3 : restart_at == 0 ? 2 : restart_at - 1];
    const Eigen::Vector4d sr = scene_single.Rms();
    std::printf(
        "%5d %3d/%-3d %6.3f %6.3f %6.3f      %+7.3f %+7.3f %+7.3f     %6.3f %6.3f %6.3f      "
        "%+7.4f   %-10s %7.3f\n",
        k, found, frames, sr(0), sr(1), sr(2), fe(0), fe(1), fe(2), f.sigma_position_m.x() * 1e3,
        f.sigma_position_m.y() * 1e3, f.sigma_position_m.z() * 1e3, fe(3),
        !measured         ? "not-found"
        : restart_at == 0 ? "none"
                          : std::to_string(restart_at).c_str(),
        after_mm);
    std::fflush(stdout);
  }
  const Eigen::Vector4d s = single.Rms(), fr = filtered.Rms();
  std::printf("\nsummary (%s side, %d scenes of %d frames)\n", side_text.c_str(), scenes, frames);
  std::printf("single-frame RMS (%d found frames): x %.3f  y %.3f  z %.3f mm  yaw %.4f deg\n",
              single.n, s(0), s(1), s(2), s(3));
  std::printf("filtered RMS (%d scenes):            x %.3f  y %.3f  z %.3f mm  yaw %.4f deg\n",
              scenes_filtered, fr(0), fr(1), fr(2), fr(3));
  std::printf("filtered / single:                   x %.2f  y %.2f  z %.2f     yaw %.2f\n",
              fr(0) / s(0), fr(1) / s(1), fr(2) / s(2), fr(3) / s(3));
  std::printf("filtered errors within 2 sigma: %d of %d (%.1f%%; x y z yaw of every scene)\n",
              within, axes, axes > 0 ? 100.0 * within / axes : 0.0);
  std::printf("single-frame errors within their own 2 sigma: %d of %d (%.1f%%)\n", single_within,
              single_axes, single_axes > 0 ? 100.0 * single_within / single_axes : 0.0);
  std::printf(
      "%.0f mm jump restarts: at the 1st moved frame %d, at the 2nd %d, none %d, moved "
      "frames not both found %d\n",
      kJumpMm, restart_hist[0], restart_hist[1], restart_hist[2], restart_hist[3]);
  return 0;
}
