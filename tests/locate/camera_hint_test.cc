// A window too bright or too dark is bad_input with a camera hint (issue 15) where it cannot
// decide, and carries the hint where it found the pallet: the exposure factor that takes the
// window to the target grey level, and the window as the metering region; a well exposed frame
// has none.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pallet/locate/localizer.h"
#include "pallet/locate/report.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

LocalizeResult LocateShort(const std::string& overrides, Pose* truth = nullptr) {
  const RenderedFrame frame = RenderStereoFrame(
      ParseScene("base: short_nominal.yaml\n" + overrides, "hint_test.yaml", kScenes), 5);
  if (truth != nullptr) *truth = frame.camera_from_pallet;
  const Localizer localizer(frame.rig);
  return localizer.Localize(frame.left, frame.right, PalletSide::kShort,
                            DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort));
}

// A frame out of the exposure range is found within 3 mm where the localizer can tell, else
// bad_input for `reason`, never no_pallet.
void ExpectFoundOrBadInput(const LocalizeResult& r, const Pose& truth, const char* reason) {
  if (r.status == Status::kFound) {
    ASSERT_FALSE(r.pallets.empty());
    const Eigen::Vector3d error =
        r.pallets[0].camera_from_pallet.translation() - truth.translation();
    EXPECT_LT(error.norm(), 0.003) << r.message;
  } else {
    ASSERT_EQ(r.status, Status::kBadInput) << r.message;
    EXPECT_NE(r.message.find(reason), std::string::npos) << r.message;
  }
}

TEST(CameraHint, BrightFrameAsksForLessExposureOnTheWindow) {
  Pose truth;
  const LocalizeResult r = LocateShort("name: bright\nsensor: {exposure_ms: 24}\n", &truth);
  // Found where the face's edges still show (the detection from edges); the hint goes with it.
  ExpectFoundOrBadInput(r, truth, "overexposed");
  ASSERT_TRUE(r.camera_hint.present);
  EXPECT_LE(r.camera_hint.exposure_factor, 0.5);
  EXPECT_GT(r.camera_hint.exposure_factor, 0.05);
  EXPECT_GT(r.camera_hint.saturated_share, LocalizerOptions().max_saturated_share);
  EXPECT_EQ(r.camera_hint.exposure_region_px, r.diagnostics.window.roi_px);
  EXPECT_GT(r.diagnostics.window.roi_px.area(), 0);
  const std::string json = LocalizeJson(r, nullptr);
  EXPECT_NE(json.find("\"camera_hint\""), std::string::npos);
  EXPECT_NE(json.find("\"exposure_region_px\""), std::string::npos);
}

TEST(CameraHint, DarkFrameAsksForTheFactorToTheTarget) {
  Pose truth;
  const LocalizeResult r = LocateShort("name: dark\nsensor: {exposure_ms: 1.0}\n", &truth);
  // Found where the frame shows enough of the face; the hint goes with it.
  ExpectFoundOrBadInput(r, truth, "underexposed");
  ASSERT_TRUE(r.camera_hint.present);
  const LocalizerOptions o;
  EXPECT_LT(r.camera_hint.mean_grey, o.min_mean_grey);
  EXPECT_NEAR(r.camera_hint.exposure_factor, o.target_mean_grey / r.camera_hint.mean_grey, 1e-6);
  // The rendered exposure scales the signal linearly (above the dark level): the factor takes
  // 1 ms to several ms, where the nominal scene (8 ms) is well exposed.
  EXPECT_GT(r.camera_hint.exposure_factor, 4.0);
  EXPECT_LT(r.camera_hint.exposure_factor, 16.0);
}

TEST(CameraHint, A12BitSensorsDeclaredFullScaleGivesThe8BitFramesHint) {
  // The dark frame as a 12-bit sensor delivers it in 16-bit words (levels times 16, which
  // quantises it no finer than the 8-bit frame). Its brightest level is below 1023, so the
  // inferred full scale is a 10-bit sensor's and the window reads 4 times too bright; declared
  // (stereo.input_full_scale_grey 4095), the hint is the 8-bit frame's.
  const RenderedFrame frame = RenderStereoFrame(
      ParseScene("base: short_nominal.yaml\nname: dark\nsensor: {exposure_ms: 1.0}\n",
                 "hint_test.yaml", kScenes),
      5);
  cv::Mat left, right;
  frame.left.convertTo(left, CV_16U, 16.0);
  frame.right.convertTo(right, CV_16U, 16.0);
  double lo = 0, hi = 0;
  cv::minMaxLoc(left, &lo, &hi);
  ASSERT_LT(hi, 1023.0);  // else the inference is right by chance and the test shows nothing
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort);
  const LocalizeResult eight =
      Localizer(frame.rig).Localize(frame.left, frame.right, PalletSide::kShort, expected);
  LocalizerOptions o;
  const LocalizeResult inferred =
      Localizer(frame.rig, o).Localize(left, right, PalletSide::kShort, expected);
  o.stereo.input_full_scale_grey = 4095;
  const LocalizeResult declared =
      Localizer(frame.rig, o).Localize(left, right, PalletSide::kShort, expected);
  ASSERT_TRUE(eight.camera_hint.present) << eight.message;
  ASSERT_TRUE(declared.camera_hint.present) << declared.message;
  EXPECT_NEAR(declared.camera_hint.mean_grey, eight.camera_hint.mean_grey,
              0.02 * eight.camera_hint.mean_grey);
  EXPECT_NEAR(declared.camera_hint.exposure_factor, eight.camera_hint.exposure_factor,
              0.02 * eight.camera_hint.exposure_factor);
  EXPECT_GT(inferred.camera_hint.mean_grey, 3.0 * eight.camera_hint.mean_grey);
}

TEST(CameraHint, ALevelAboveTheDeclaredFullScaleIsBadInput) {
  // A sensor that fills the 16-bit word, configured as a 12-bit one: bad input naming the
  // option, not a window read as saturated.
  const RenderedFrame frame =
      RenderStereoFrame(ParseScene("base: short_nominal.yaml\n", "hint_test.yaml", kScenes), 5);
  cv::Mat left, right;
  frame.left.convertTo(left, CV_16U, 256.0);
  frame.right.convertTo(right, CV_16U, 256.0);
  LocalizerOptions o;
  o.stereo.input_full_scale_grey = 4095;
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort);
  const LocalizeResult r =
      Localizer(frame.rig, o).Localize(left, right, PalletSide::kShort, expected);
  EXPECT_EQ(r.status, Status::kBadInput) << r.message;
  EXPECT_TRUE(r.pallets.empty());
  EXPECT_NE(r.message.find("input_full_scale_grey"), std::string::npos) << r.message;
  // 8-bit frames with a 12-bit full scale set: the same.
  const LocalizeResult eight =
      Localizer(frame.rig, o).Localize(frame.left, frame.right, PalletSide::kShort, expected);
  EXPECT_EQ(eight.status, Status::kBadInput) << eight.message;
  EXPECT_NE(eight.message.find("8-bit"), std::string::npos) << eight.message;
  // And an option out of its range is refused where the localizer is made.
  o.stereo.input_full_scale_grey = 100;
  EXPECT_THROW(Localizer(frame.rig, o), std::invalid_argument);
}

TEST(CameraHint, WellExposedFrameHasNone) {
  const LocalizeResult r = LocateShort("name: nominal\n");
  EXPECT_EQ(r.status, Status::kFound) << r.message;
  EXPECT_FALSE(r.camera_hint.present);
  EXPECT_EQ(LocalizeJson(r, nullptr).find("camera_hint"), std::string::npos);
  // Its window's exposure is measured all the same (the evaluation records it).
  EXPECT_EQ(r.camera_hint.exposure_region_px, r.diagnostics.window.roi_px);
  EXPECT_GE(r.camera_hint.mean_grey, LocalizerOptions().min_mean_grey);
  EXPECT_LE(r.camera_hint.saturated_share, LocalizerOptions().max_saturated_share);
}

}  // namespace
}  // namespace pallet
