// The image input of the localizer: fuzzed bytes decoded as images (cv::imdecode, as
// cv::imread decodes a file), a rig fitted to them or not, rectified or raw, fuzzed search window
// overrides, matcher settings and expected face centre, all through the real Localize, then the
// JSON and the overlay. Localize never throws for a frame; the Localizer's constructor throws
// std::invalid_argument for a rig or options it cannot use, SplitSideBySide InputError for a frame
// it cannot split. Anything else, or an input that takes long, is a finding.
//
// The input: the image files and the flags (long side, side-by-side) as tests/fuzz/frame_files.h
// lays them out, then the parameters. Parameters the input does not reach are at their defaults:
// a rectified rig of the frames' size with f = 0.547 * width (a ZED's HD720 ratio) and a 120 mm
// baseline, no overrides, the side's nominal expected centre.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "frame_files.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"
#include "pallet/locate/localizer.h"
#include "pallet/locate/report.h"

namespace {

using pallet::PalletSide;

// The focal length of the default rig per pixel of width (700 px at 1280).
constexpr double kFocalPerWidth = 700.0 / 1280.0;

// As ReadImage decodes a file: what OpenCV cannot decode (or refuses, as an image above its
// pixel limit) is no image.
cv::Mat Decode(const std::vector<uint8_t>& bytes) {
  if (bytes.empty()) return cv::Mat();
  try {
    return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    return cv::Mat();
  }
}

// Any double, NaN and infinities included.
double AnyDouble(FuzzedDataProvider& input) {
  const uint64_t bits = input.ConsumeIntegral<uint64_t>();
  double value = 0.0;
  std::memcpy(&value, &bits, sizeof(value));
  return value;
}

// Mostly a value in [lo, hi], sometimes any double.
double Number(FuzzedDataProvider& input, double lo, double hi) {
  return input.ConsumeBool() ? AnyDouble(input) : input.ConsumeFloatingPointInRange(lo, hi);
}

pallet::StereoRig MakeRig(FuzzedDataProvider& input, cv::Size frame_size) {
  cv::Size size = frame_size;
  if (input.ConsumeBool()) {
    // Any size up to the ZED's largest (2K), which need not fit the frames.
    size = cv::Size(input.ConsumeIntegralInRange(0, 2208), input.ConsumeIntegralInRange(0, 1242));
  }
  double focal_px = kFocalPerWidth * size.width;
  if (input.ConsumeBool()) focal_px = Number(input, 1.0, 3000.0);
  double baseline_m = 0.12;
  if (input.ConsumeBool()) baseline_m = Number(input, 0.01, 0.5);
  pallet::StereoRig rig = pallet::MakeRectifiedRig(size, focal_px, baseline_m);
  if (input.ConsumeBool()) {
    // A raw rig: lens distortion, a rotation between the cameras, an offset of the principal
    // point.
    for (pallet::CameraIntrinsics* camera : {&rig.left, &rig.right}) {
      camera->distortion.resize(5);
      for (double& k : camera->distortion) k = Number(input, -0.3, 0.3);
      camera->K(0, 2) += Number(input, -20.0, 20.0);
      camera->K(1, 2) += Number(input, -20.0, 20.0);
    }
    const cv::Vec3d rotation(Number(input, -0.01, 0.01), Number(input, -0.01, 0.01),
                             Number(input, -0.01, 0.01));
    if (cv::checkRange(rotation)) cv::Rodrigues(rotation, rig.R);
    rig.T(1) = Number(input, -0.002, 0.002);
    rig.T(2) = Number(input, -0.002, 0.002);
  }
  return rig;
}

pallet::LocalizerOptions MakeOptions(FuzzedDataProvider& input, cv::Size size) {
  pallet::LocalizerOptions options;
  pallet::SearchWindowOptions& window = options.stereo.window;
  if (input.ConsumeBool()) {
    if (input.ConsumeBool()) {
      window.roi_override_px = cv::Rect(input.ConsumeIntegral<int>(), input.ConsumeIntegral<int>(),
                                        input.ConsumeIntegral<int>(), input.ConsumeIntegral<int>());
    } else {
      window.roi_override_px = cv::Rect(input.ConsumeIntegralInRange(-64, size.width + 64),
                                        input.ConsumeIntegralInRange(-64, size.height + 64),
                                        input.ConsumeIntegralInRange(0, size.width + 64),
                                        input.ConsumeIntegralInRange(0, size.height + 64));
    }
  }
  if (input.ConsumeBool()) {
    window.min_disparity_override_px = Number(input, -8.0, size.width);
    window.max_disparity_override_px = Number(input, -8.0, size.width);
  }
  if (input.ConsumeBool()) {
    window.margin_mm = Number(input, 0.0, 200.0);
    window.depth_margin_mm = Number(input, 0.0, 200.0);
  }
  pallet::DisparityOptions& disparity = options.stereo.disparity;
  switch (input.ConsumeIntegralInRange(0, 2)) {
    case 1:
      disparity.matcher = pallet::DisparityOptions::Matcher::kSemiGlobal;
      break;
    case 2:
      disparity.matcher = pallet::DisparityOptions::Matcher::kBlockMatching;
      break;
    default:
      break;
  }
  // Every other row (the OpenCV matchers' option; the default matcher has none).
  if (input.ConsumeBool()) {
    disparity.block_matching.match_row_step = 2;
    disparity.semi_global.match_row_step = 2;
  }
  disparity.subpixel_refinement = !input.ConsumeBool();
  options.refinement.enabled = !input.ConsumeBool();
  return options;
}

Eigen::Vector3d MakeExpected(FuzzedDataProvider& input, const pallet::LocalizerOptions& options,
                             PalletSide side) {
  Eigen::Vector3d expected = pallet::DefaultExpectedFaceCenter(options.envelope, side);
  if (input.ConsumeBool()) {
    expected += Eigen::Vector3d(Number(input, -0.3, 0.3), Number(input, -0.3, 0.3),
                                Number(input, -0.8, 1.5));
  }
  return expected;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // One thread: the machine is shared, and a slow input should not hide behind a thread pool.
  cv::setNumThreads(0);
  return 0;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size,
                                          unsigned int seed) {
  return pallet::fuzz::MutateFrameInput(data, size, max_size, seed);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider input(data, size);
  const pallet::fuzz::FrameFiles files = pallet::fuzz::ConsumeFrameFiles(input);
  const PalletSide side =
      (files.flags & pallet::fuzz::kLongSide) ? PalletSide::kLong : PalletSide::kShort;
  cv::Mat left = Decode(files.first), right = Decode(files.second);
  if (files.flags & pallet::fuzz::kSideBySide) {
    try {
      pallet::SplitSideBySide(left, &left, &right);  // safe with left as the frame
    } catch (const pallet::InputError&) {
      return 0;
    }
  }

  const pallet::StereoRig rig = MakeRig(input, left.size());
  const pallet::LocalizerOptions options = MakeOptions(input, left.size());
  const Eigen::Vector3d expected = MakeExpected(input, options, side);
  std::unique_ptr<pallet::Localizer> localizer;
  try {
    localizer = std::make_unique<pallet::Localizer>(rig, options);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const pallet::LocalizeResult result = localizer->Localize(left, right, side, expected);
  const std::string json = pallet::LocalizeJson(result);
  // A replayed finding shows what the localizer made of it: PALLET_FUZZ_VERBOSE=1.
  static const bool verbose = std::getenv("PALLET_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "%s\n", json.c_str());
  if (result.status != pallet::Status::kBadInput) {
    // The frame went through the depth stage, so the overlay can be drawn on it.
    const cv::Mat overlay = pallet::DrawOverlay(pallet::RectifiedLeftImage(rig, left), result,
                                                localizer->rectification());
    static_cast<void>(overlay);
  }
  return 0;
}
