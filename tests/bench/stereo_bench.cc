// Speed of the depth stage (rectification + matching + refinement + cloud) on the search window
// and of the whole Localize call (depth stage, face plane, pockets, Ceres refinement), against
// OpenCV's SGBM (3-way) on the full frame with 128 disparities, measured in the same run.
// The rack's beam (BeamLocator::Locate, depth stage included) on the empty slots of both sides,
// and the free-volume check on them (VolumeChecker::CheckOnBeam: the beam, then the volume of a
// pallet put down: 880 x 400 x 1200 mm short side first, 1280 x 400 x 800 mm long side first).
// Scenes are rendered once at start-up. Run with --benchmark_repetitions=N for median and spread;
// peak_rss_mb is the process's peak resident memory.
#include <sys/resource.h>

#include <map>
#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>

#include "pallet/locate/localizer.h"
#include "pallet/rack/beam.h"
#include "pallet/rack/volume.h"
#include "pallet/stereo/stereo_matcher.h"
#include "pallet/synth/renderer.h"

namespace {

double PeakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

const pallet::RenderedFrame& Frame(const std::string& scene_file) {
  static std::map<std::string, pallet::RenderedFrame> frames;
  auto it = frames.find(scene_file);
  if (it == frames.end()) {
    const pallet::Scene scene =
        pallet::LoadScene(std::string(PALLET_SOURCE_DIR) + "/scenes/" + scene_file);
    it = frames.emplace(scene_file, pallet::RenderStereoFrame(scene, 1)).first;
  }
  return it->second;
}

void DepthStage(benchmark::State& state, const std::string& scene_file, pallet::PalletSide side,
                const pallet::DisparityOptions& disparity = pallet::DisparityOptions()) {
  const pallet::RenderedFrame& frame = Frame(scene_file);
  pallet::StereoOptions options;
  options.disparity = disparity;
  const pallet::StereoMatcher matcher(frame.rig, options);
  const Eigen::Vector3d expected =
      pallet::DefaultExpectedFaceCenter(pallet::EnvelopeOptions(), side);
  pallet::StereoResult result;
  std::map<std::string, double> stage_ms;
  for (auto _ : state) {
    result = matcher.Run(frame.left, frame.right, side, expected);
    benchmark::DoNotOptimize(result.cloud.points_m.data);
    for (const auto& [stage, ms] : result.timings.stages_ms) stage_ms[stage] += ms;
  }
  if (!result.ok) state.SkipWithError(result.message.c_str());
  // The mean time of each stage over the iterations.
  for (const auto& [stage, ms] : stage_ms) {
    state.counters[stage + "_ms"] = ms / static_cast<double>(state.iterations());
  }
  state.counters["window_px"] = result.window.roi_px.area();
  state.counters["valid_px"] = result.cloud.ValidCount();
  state.counters["peak_rss_mb"] = PeakRssMb();
}

void Localize(benchmark::State& state, const std::string& scene_file, pallet::PalletSide side) {
  const pallet::RenderedFrame& frame = Frame(scene_file);
  const pallet::Localizer localizer(frame.rig);
  pallet::LocalizeResult result;
  std::map<std::string, double> stage_ms;
  for (auto _ : state) {
    result = localizer.Localize(frame.left, frame.right, side);
    benchmark::DoNotOptimize(result.pallets.data());
    for (const auto& [stage, ms] : result.timings.stages_ms) stage_ms[stage] += ms;
  }
  if (result.status != pallet::Status::kFound) state.SkipWithError(result.message.c_str());
  for (const auto& [stage, ms] : stage_ms) {
    state.counters[stage + "_ms"] = ms / static_cast<double>(state.iterations());
  }
  state.counters["peak_rss_mb"] = PeakRssMb();
}

void Beam(benchmark::State& state, const std::string& scene_file, double edge_depth_m) {
  const pallet::RenderedFrame& frame = Frame(scene_file);
  pallet::BeamOptions options;
  options.expected_edge_m = Eigen::Vector3d(0.0, 0.072, edge_depth_m);
  const pallet::BeamLocator locator(frame.rig, options);
  pallet::BeamResult result;
  std::map<std::string, double> stage_ms;
  for (auto _ : state) {
    result = locator.Locate(frame.left, frame.right);
    benchmark::DoNotOptimize(result.edge_m.data());
    for (const auto& [stage, ms] : result.timings.stages_ms) stage_ms[stage] += ms;
  }
  if (result.status != pallet::Status::kFound) state.SkipWithError(result.message.c_str());
  for (const auto& [stage, ms] : stage_ms) {
    state.counters[stage + "_ms"] = ms / static_cast<double>(state.iterations());
  }
  state.counters["peak_rss_mb"] = PeakRssMb();
}

void Volume(benchmark::State& state, const std::string& scene_file, double edge_depth_m,
            const Eigen::Vector3d& size_m) {
  const pallet::RenderedFrame& frame = Frame(scene_file);
  const pallet::VolumeChecker checker(frame.rig);
  const Eigen::Vector3d expected(0.0, 0.072, edge_depth_m);
  pallet::VolumeResult result;
  std::map<std::string, double> stage_ms;
  for (auto _ : state) {
    result = checker.CheckOnBeam(frame.left, frame.right, size_m, expected);
    benchmark::DoNotOptimize(result.seen_share);
    for (const auto& [stage, ms] : result.timings.stages_ms) stage_ms[stage] += ms;
  }
  if (result.status == pallet::VolumeStatus::kBadInput ||
      result.beam.status != pallet::Status::kFound) {
    state.SkipWithError(result.message.c_str());
  }
  for (const auto& [stage, ms] : stage_ms) {
    state.counters[stage + "_ms"] = ms / static_cast<double>(state.iterations());
  }
  state.counters["peak_rss_mb"] = PeakRssMb();
}

void FullFrameSgbm(benchmark::State& state, const std::string& scene_file) {
  const pallet::RenderedFrame& frame = Frame(scene_file);
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 128, 5, 8 * 25, 32 * 25, 1, 63, 10, 100,
                                                        1, cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat disparity;
  for (auto _ : state) {
    sgbm->compute(frame.left, frame.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  state.counters["peak_rss_mb"] = PeakRssMb();
}

void BM_DepthStageShortHD720(benchmark::State& s) {
  DepthStage(s, "short_nominal.yaml", pallet::PalletSide::kShort);
}
void BM_DepthStageLongHD1080(benchmark::State& s) {
  DepthStage(s, "long_nominal.yaml", pallet::PalletSide::kLong);
}
// StereoBM matching every other row (BlockMatchingOptions::match_row_step, off by default).
void BM_DepthStageLongHD1080RowStep2(benchmark::State& s) {
  pallet::DisparityOptions disparity;
  disparity.matcher = pallet::DisparityOptions::Matcher::kBlockMatching;
  disparity.block_matching.match_row_step = 2;
  DepthStage(s, "long_nominal.yaml", pallet::PalletSide::kLong, disparity);
}
// The same with each matcher (DisparityOptions::matcher).
pallet::DisparityOptions WithMatcher(pallet::DisparityOptions::Matcher matcher) {
  pallet::DisparityOptions disparity;
  disparity.matcher = matcher;
  return disparity;
}
void BM_DepthStageShortHD720StereoBM(benchmark::State& s) {
  DepthStage(s, "short_nominal.yaml", pallet::PalletSide::kShort,
             WithMatcher(pallet::DisparityOptions::Matcher::kBlockMatching));
}
void BM_DepthStageLongHD1080StereoBM(benchmark::State& s) {
  DepthStage(s, "long_nominal.yaml", pallet::PalletSide::kLong,
             WithMatcher(pallet::DisparityOptions::Matcher::kBlockMatching));
}
void BM_DepthStageShortHD720GradientSad(benchmark::State& s) {
  DepthStage(s, "short_nominal.yaml", pallet::PalletSide::kShort,
             WithMatcher(pallet::DisparityOptions::Matcher::kGradientSad));
}
void BM_DepthStageLongHD1080GradientSad(benchmark::State& s) {
  DepthStage(s, "long_nominal.yaml", pallet::PalletSide::kLong,
             WithMatcher(pallet::DisparityOptions::Matcher::kGradientSad));
}
// The long side without the speckle filter (DisparityOptions::speckle_window_px = 0): what the
// filter costs; its output is not what the product uses.
void BM_DepthStageLongHD1080NoSpeckle(benchmark::State& s) {
  pallet::DisparityOptions disparity;
  disparity.speckle_window_px = 0;
  DepthStage(s, "long_nominal.yaml", pallet::PalletSide::kLong, disparity);
}
void BM_LocalizeShortHD720(benchmark::State& s) {
  Localize(s, "short_nominal.yaml", pallet::PalletSide::kShort);
}
void BM_LocalizeLongHD1080(benchmark::State& s) {
  Localize(s, "long_nominal.yaml", pallet::PalletSide::kLong);
}
void BM_BeamShortHD720(benchmark::State& s) { Beam(s, "short_empty_slot.yaml", 1.0); }
void BM_BeamLongHD1080(benchmark::State& s) { Beam(s, "long_empty_slot.yaml", 1.4); }
void BM_VolumeShortHD720(benchmark::State& s) {
  Volume(s, "short_empty_slot.yaml", 1.0, Eigen::Vector3d(0.88, 0.4, 1.2));
}
void BM_VolumeLongHD1080(benchmark::State& s) {
  Volume(s, "long_empty_slot.yaml", 1.4, Eigen::Vector3d(1.28, 0.4, 0.8));
}
void BM_SgbmFullFrame128HD720(benchmark::State& s) { FullFrameSgbm(s, "short_nominal.yaml"); }
void BM_SgbmFullFrame128HD1080(benchmark::State& s) { FullFrameSgbm(s, "long_nominal.yaml"); }

BENCHMARK(BM_DepthStageShortHD720)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_SgbmFullFrame128HD720)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_DepthStageLongHD1080)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_DepthStageLongHD1080RowStep2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(BM_DepthStageShortHD720StereoBM)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(BM_DepthStageLongHD1080StereoBM)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(BM_DepthStageShortHD720GradientSad)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(BM_DepthStageLongHD1080GradientSad)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(BM_DepthStageLongHD1080NoSpeckle)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(BM_LocalizeShortHD720)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_LocalizeLongHD1080)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_SgbmFullFrame128HD1080)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_BeamShortHD720)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_BeamLongHD1080)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_VolumeShortHD720)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_VolumeLongHD1080)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);

}  // namespace

BENCHMARK_MAIN();
