// The localizer against the renderer's ground truth: pose accuracy and honest 1-sigma inside the
// envelope on both sides, the statuses of blocked pockets, negatives and poses outside the
// envelope, and bad input.
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pallet/locate/localizer.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace {

using namespace pallet;

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

RenderedFrame Render(const std::string& yaml, uint64_t seed = 3) {
  return RenderStereoFrame(ParseScene(yaml, "localizer_test.yaml", kScenes), seed);
}

double YawDeg(const Pose& pose) { return YawPitchRollFromRotation(pose.linear()).yaw_deg; }

// A frame of the appearance suite (scenes/suites/appearance.yaml): the base scene with a random
// appearance of `texture_seed`, the pallet moved by `offset_mm` and turned by `yaw_deg` as the
// evaluation does (the rack follows it up and down), rendered with `noise_seed`.
RenderedFrame AppearanceFrame(const std::string& base, uint64_t texture_seed, uint64_t noise_seed,
                              const Eigen::Vector3d& offset_mm, double yaw_deg) {
  Scene scene = ParseScene("base: " + base + "\nname: appearance\nappearance: random\n",
                           "localizer_test.yaml", kScenes);
  scene.texture_seed = texture_seed;
  YawPitchRoll angles = YawPitchRollFromRotation(scene.pallet.camera_from_pallet.linear());
  angles.yaw_deg += yaw_deg;
  scene.pallet.camera_from_pallet = PoseFromMillimetresAndDegrees(
      scene.pallet.camera_from_pallet.translation() * 1000.0 + offset_mm, angles);
  scene.rack.camera_from_rack.translation().y() += offset_mm.y() / 1000.0;
  scene.Check();
  return RenderStereoFrame(scene, noise_seed);
}

// Checks the estimate of a found pallet against the truth: the per-frame worst case
// (3 mm, 0.3 deg) as the hard limit, and the error within 4 sigma on each axis.
void ExpectAccurate(const RenderedFrame& frame, const LocalizeResult& r) {
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  ASSERT_EQ(r.pallets.size(), 1u);
  const PalletEstimate& p = r.pallets[0];
  const Eigen::Vector3d error =
      (p.camera_from_pallet.translation() - frame.camera_from_pallet.translation()) * 1000.0;
  const double yaw_error = p.angles.yaw_deg - YawDeg(frame.camera_from_pallet);
  EXPECT_LT(error.cwiseAbs().maxCoeff(), 1.0) << error.transpose();
  EXPECT_LT(std::abs(yaw_error), 0.1);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(p.sigma_position_m(i), 0.0);
    EXPECT_LT(std::abs(error(i)), 4 * p.sigma_position_m(i) * 1000.0) << "axis " << i;
  }
  EXPECT_LT(std::abs(yaw_error), 4 * p.sigma_yaw_deg);
  EXPECT_GT(p.score, 0.5);
  // The pockets are where the truth has them.
  for (int k = 0; k < 2; ++k) {
    EXPECT_FALSE(p.pockets[k].blocked);
    EXPECT_LT((p.pockets[k].center_m - frame.pockets[k].center_in_camera).norm(), 0.002);
    EXPECT_NEAR(p.pockets[k].width_m, frame.pockets[k].width_m, 1e-6);
  }
}

TEST(LocalizerTest, ShortSideNominalIsMillimetreAccurate) {
  const RenderedFrame frame = Render("base: short_nominal.yaml\n");
  const Localizer localizer(frame.rig);
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kShort);
  ExpectAccurate(frame, r);
  // Every stage reports its time.
  EXPECT_GT(r.timings.TotalMs(), 0.0);
  bool has_pose_refine = false;
  for (const auto& stage : r.timings.stages_ms) has_pose_refine |= stage.first == "pose_refine";
  EXPECT_TRUE(has_pose_refine);
}

TEST(LocalizerTest, ShortSideAtEnvelopeCornerYawed) {
  const RenderedFrame frame =
      Render("base: short_nominal.yaml\npallet: {position_mm: [-28, 17, 976], yaw_deg: -2.5}\n");
  const Localizer localizer(frame.rig);
  ExpectAccurate(frame, localizer.Localize(frame.left, frame.right, PalletSide::kShort));
}

TEST(LocalizerTest, LongSideAtHd1080) {
  const RenderedFrame frame =
      Render("base: long_nominal.yaml\npallet: {position_mm: [22, -13, 1331], yaw_deg: 1.7}\n");
  const Localizer localizer(frame.rig);
  ExpectAccurate(frame, localizer.Localize(frame.left, frame.right, PalletSide::kLong));
}

TEST(LocalizerTest, RefinementBeatsTheCoarsePose) {
  const RenderedFrame frame = Render(
      "base: short_nominal.yaml\npallet: {position_mm: [11.3, -7.7, 957.4], yaw_deg: 1.2}\n");
  const Localizer localizer(frame.rig);
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  const Eigen::Vector3d truth = frame.camera_from_pallet.translation();
  const double refined = (r.pallets[0].camera_from_pallet.translation() - truth).norm();
  const double coarse = (r.pallets[0].coarse_camera_from_pallet.translation() - truth).norm();
  EXPECT_LT(refined, 0.001);
  EXPECT_LT(refined, coarse);
  EXPECT_GT(r.pallets[0].edge_observations, 50);
  EXPECT_GT(r.pallets[0].plane_observations, 50);
}

TEST(LocalizerTest, CoarsePoseAloneIsLowConfidenceButClose) {
  const RenderedFrame frame = Render(
      "base: short_nominal.yaml\npallet: {position_mm: [-14.2, 9.1, 941.3], yaw_deg: -1.4}\n");
  LocalizerOptions options;
  options.refinement.enabled = false;
  const Localizer localizer(frame.rig, options);
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(r.status, Status::kLowConfidence) << r.message;
  ASSERT_EQ(r.pallets.size(), 1u);
  const Eigen::Vector3d error =
      (r.pallets[0].camera_from_pallet.translation() - frame.camera_from_pallet.translation()) *
      1e3;
  // The template's 5 mm cells, and the plane's fit.
  EXPECT_LT(std::abs(error.x()), 5.0);
  EXPECT_LT(std::abs(error.y()), 5.0);
  EXPECT_LT(std::abs(error.z()), 2.0);
  EXPECT_GT(r.pallets[0].sigma_position_m.x(), 0.002);
}

TEST(LocalizerTest, BlockedPocketIsReportedAsSuch) {
  const RenderedFrame frame = Render("base: short_blocked_left.yaml\n");
  const Localizer localizer(frame.rig);
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(r.status, Status::kPocketBlocked) << r.message;
  EXPECT_NE(r.message.find("left pocket"), std::string::npos) << r.message;
  ASSERT_EQ(r.pallets.size(), 1u);
  EXPECT_TRUE(r.pallets[0].pockets[0].blocked);
  EXPECT_FALSE(r.pallets[0].pockets[1].blocked);
}

TEST(LocalizerTest, LongSideBlockedRightPocket) {
  const RenderedFrame frame = Render("base: long_blocked_right.yaml\n");
  const Localizer localizer(frame.rig);
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kLong);
  ASSERT_EQ(r.status, Status::kPocketBlocked) << r.message;
  EXPECT_FALSE(r.pallets[0].pockets[0].blocked);
  EXPECT_TRUE(r.pallets[0].pockets[1].blocked);
}

// Scenes without a usable pallet face: no_pallet and no pose.
class NegativeSceneTest : public ::testing::TestWithParam<const char*> {};

TEST_P(NegativeSceneTest, IsNoPallet) {
  const RenderedFrame frame = Render(std::string("base: ") + GetParam() + "\n");
  const Localizer localizer(frame.rig);
  // short_wrong_side holds a long-side pallet: the request is for the short side.
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kShort);
  EXPECT_EQ(r.status, Status::kNoPallet) << r.message;
  EXPECT_TRUE(r.pallets.empty());
  EXPECT_FALSE(r.message.empty());
}

INSTANTIATE_TEST_SUITE_P(Scenes, NegativeSceneTest,
                         ::testing::Values("short_empty_slot.yaml", "short_fake_face.yaml",
                                           "short_boxes.yaml", "short_wrong_side.yaml"));

// A pallet turned the other way, its short side where the long side was asked for, between two
// neighbours of its kind: the slot holds no long side (no_pallet, naming the side it shows), not
// "cannot tell" because the long side's outer blocks would lie where the neighbours' faces are.
TEST(LocalizerTest, PalletShowingItsOtherSideIsNoPalletOfTheAskedSide) {
  const RenderedFrame frame = Render(
      "base: long_nominal.yaml\n"
      "pallet: {side: short, position_mm: [-12, 8, 1358]}\n"
      "rack: {bay_width_mm: 2700}\n"
      "neighbours: {offsets_mm: [-900, 900]}\n");
  const LocalizeResult r =
      Localizer(frame.rig).Localize(frame.left, frame.right, PalletSide::kLong);
  EXPECT_EQ(r.status, Status::kNoPallet) << r.message;
  EXPECT_TRUE(r.pallets.empty());
  EXPECT_NE(r.message.find("shows the short side"), std::string::npos) << r.message;
  EXPECT_FALSE(r.window_check.ran);

  // Without the other side's template the same frame cannot show that the slot holds no long
  // side: the window check finds the long side's parts unmeasured.
  LocalizerOptions options;
  options.face_template.recognise_other_side = false;
  const LocalizeResult without =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kLong);
  EXPECT_NE(without.status, Status::kFound) << without.message;
  EXPECT_EQ(without.message.find("shows the short side"), std::string::npos) << without.message;

  // Asked for the short side, the same frame is found where the truth has it.
  const LocalizeResult short_side = Localizer(frame.rig).Localize(
      frame.left, frame.right, PalletSide::kShort, Eigen::Vector3d(0.0, 0.0, 1.35));
  ASSERT_EQ(short_side.status, Status::kFound) << short_side.message;
  const Eigen::Vector3d error = (short_side.pallets[0].camera_from_pallet.translation() -
                                 frame.camera_from_pallet.translation()) *
                                1000.0;
  EXPECT_LT(error.cwiseAbs().maxCoeff(), 2.0) << error.transpose();
}

// Two short faces side by side (20 mm apart, 1.4 m away) in a window that holds both: the one at
// the expected position is measured, the other reported as pallets[1] with the template's pose,
// never fitted into the first.
TEST(LocalizerTest, SecondPalletInTheWindowIsReportedNotFitted) {
  const RenderedFrame frame = Render(
      "base: short_nominal.yaml\n"
      "pallet: {position_mm: [-410, 0, 1400]}\n"
      "rack: {position_mm: [0, 0, 1400]}\n"
      "neighbours: {offsets_mm: [410]}\n");
  LocalizerOptions options;
  options.stereo.window.roi_override_px = cv::Rect(200, 290, 1080, 140);  // both faces
  const Localizer localizer(frame.rig, options);
  const Eigen::Vector3d expected(-0.41, 0.0, 1.4);
  const LocalizeResult r =
      localizer.Localize(frame.left, frame.right, PalletSide::kShort, expected);
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  ASSERT_EQ(r.pallets.size(), 2u) << r.message;
  EXPECT_NE(r.message.find("a second short side"), std::string::npos) << r.message;
  const PalletEstimate& first = r.pallets[0];
  EXPECT_FALSE(first.coarse_only);
  const Eigen::Vector3d error =
      (first.camera_from_pallet.translation() - frame.camera_from_pallet.translation()) * 1000.0;
  EXPECT_LT(error.cwiseAbs().maxCoeff(), 1.0) << error.transpose();
  const PalletEstimate& second = r.pallets[1];
  EXPECT_TRUE(second.coarse_only);
  const Eigen::Vector3d second_error =
      (second.camera_from_pallet.translation() - Eigen::Vector3d(0.41, 0.0, 1.4)) * 1000.0;
  EXPECT_LT(second_error.head<2>().cwiseAbs().maxCoeff(), 10.0) << second_error.transpose();
  EXPECT_LT(std::abs(second_error.z()), 10.0) << second_error.transpose();
  EXPECT_GT(second.sigma_position_m.x(), 0.001);  // the template's cell, not a measurement

  // In the default window (the envelope's), or without the search, one pallet.
  const LocalizeResult default_window =
      Localizer(frame.rig).Localize(frame.left, frame.right, PalletSide::kShort, expected);
  ASSERT_EQ(default_window.status, Status::kFound) << default_window.message;
  EXPECT_EQ(default_window.pallets.size(), 1u);
  options.face_template.report_second_pallet = false;
  const LocalizeResult alone =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kShort, expected);
  ASSERT_EQ(alone.status, Status::kFound) << alone.message;
  EXPECT_EQ(alone.pallets.size(), 1u);
  // The same measurement (the larger grid moves only the refinement's starting point).
  EXPECT_LT(
      (alone.pallets[0].camera_from_pallet.translation() - first.camera_from_pallet.translation())
          .norm(),
      1e-4);
}

TEST(LocalizerTest, OutsideTheEnvelopeIsReportedWithItsPose) {
  const RenderedFrame frame = Render("base: short_outside_lateral.yaml\n");
  const Localizer localizer(frame.rig);
  const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(r.status, Status::kOutsideEnvelope) << r.message;
  ASSERT_EQ(r.pallets.size(), 1u);
  EXPECT_NEAR(r.pallets[0].offset_from_expected_m.x(), 0.060, 0.002);
  EXPECT_NE(r.message.find("lateral"), std::string::npos) << r.message;
}

// Farther off than the first search reaches (its template searches 40 mm beyond the envelope):
// the wider search finds the face and a search centred on it measures it, so the pose is where
// the pallet is (within its 3-sigma), never clamped to the search range's edge (issue 16).
TEST(LocalizerTest, FarOutsideTheEnvelopeIsMeasuredNotClampedOrMissed) {
  const struct {
    const char* scene;
    Eigen::Vector3d truth_offset_m;
  } cases[] = {
      {"pallet: {position_mm: [120, 0, 950]}\n", {0.120, 0.0, 0.0}},
      {"pallet: {position_mm: [-100, 0, 950]}\n", {-0.100, 0.0, 0.0}},
      {"pallet: {position_mm: [0, 0, 1090]}\n", {0.0, 0.0, 0.140}},
      {"pallet: {position_mm: [0, -110, 950]}\n", {0.0, -0.110, 0.0}},
  };
  for (const auto& c : cases) {
    const RenderedFrame frame = Render(std::string("base: short_nominal.yaml\n") + c.scene);
    const Localizer localizer(frame.rig);
    const LocalizeResult r = localizer.Localize(frame.left, frame.right, PalletSide::kShort);
    ASSERT_EQ(r.status, Status::kOutsideEnvelope) << c.scene << r.message;
    ASSERT_FALSE(r.pallets.empty());
    const PalletEstimate& p = r.pallets[0];
    EXPECT_FALSE(p.coarse_only);
    const Eigen::Vector3d error =
        p.camera_from_pallet.translation() - frame.camera_from_pallet.translation();
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(std::abs(error[k]), 3 * p.sigma_position_m[k]) << c.scene << " axis " << k;
    }
    EXPECT_LT((p.offset_from_expected_m - c.truth_offset_m).norm(), 0.002) << c.scene;
  }
  // With the wider search off, a face found at the first search's edge is no pose to act on.
  LocalizerOptions options;
  options.wide_search.enabled = false;
  const RenderedFrame frame =
      Render("base: short_nominal.yaml\npallet: {position_mm: [-100, 0, 950]}\n");
  const LocalizeResult r =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kShort);
  EXPECT_NE(r.status, Status::kFound) << r.message;
  EXPECT_TRUE(r.pallets.empty()) << r.message;
}

TEST(LocalizerTest, BadInputGetsAStatusNotAnException) {
  const RenderedFrame frame = Render("base: short_nominal.yaml\n");
  const Localizer localizer(frame.rig);
  const cv::Mat black = cv::Mat::zeros(frame.left.size(), frame.left.type());
  LocalizeResult r = localizer.Localize(black, black, PalletSide::kShort);
  EXPECT_EQ(r.status, Status::kBadInput);
  EXPECT_NE(r.message.find("black"), std::string::npos) << r.message;
  EXPECT_TRUE(r.pallets.empty());

  const cv::Mat grey(frame.left.size(), frame.left.type(), cv::Scalar(128));
  r = localizer.Localize(grey, grey, PalletSide::kShort);
  EXPECT_EQ(r.status, Status::kBadInput);
  EXPECT_NE(r.message.find("textureless"), std::string::npos) << r.message;

  cv::Mat small;
  cv::resize(frame.left, small, cv::Size(640, 360));
  r = localizer.Localize(small, small, PalletSide::kShort);
  EXPECT_EQ(r.status, Status::kBadInput);
  EXPECT_NE(r.message.find("calibrated for"), std::string::npos) << r.message;

  r = localizer.Localize(frame.left, frame.right(cv::Rect(0, 0, 1000, 720)), PalletSide::kShort);
  EXPECT_EQ(r.status, Status::kBadInput);

  r = localizer.Localize(frame.left, frame.right, PalletSide::kShort,
                         Eigen::Vector3d(0.0, std::nan(""), 0.95));
  EXPECT_EQ(r.status, Status::kBadInput);
  EXPECT_NE(r.message.find("not finite"), std::string::npos) << r.message;

  r = localizer.Localize(cv::Mat(), cv::Mat(), PalletSide::kShort);
  EXPECT_EQ(r.status, Status::kBadInput);
}

// Too dark or too bright to tell an empty slot from a pallet: bad_input with the reason, never
// no_pallet (the truck must not conclude that the slot is empty) and never a pose; or, where the
// pallet is there and was measured all the same, found with the right pose. Both with a camera
// hint.
TEST(LocalizerTest, BadExposureIsBadInputNotNoPallet) {
  struct Case {
    const char* yaml;
    const char* reason;
  };
  const Case cases[] = {
      {"base: short_dim.yaml\n", "underexposed"},
      {"base: short_empty_slot.yaml\nsensor: {exposure_ms: 1.1}\n", "underexposed"},
      {"base: short_nominal.yaml\nsensor: {exposure_ms: 16}\n", "overexposed"},
      {"base: short_overexposed.yaml\n", "overexposed"},
  };
  for (const Case& c : cases) {
    const RenderedFrame frame = Render(c.yaml);
    const LocalizeResult r = Localizer(frame.rig).Localize(frame.left, frame.right, frame.side);
    // Either way the camera is told what to change.
    EXPECT_TRUE(r.camera_hint.present) << c.yaml;
    if (r.status == Status::kFound && frame.pallet_present) {
      // The depth stage measured enough of the face despite the exposure: then the pose must be
      // right.
      ASSERT_FALSE(r.pallets.empty());
      const Eigen::Vector3d error =
          r.pallets[0].camera_from_pallet.translation() - frame.camera_from_pallet.translation();
      EXPECT_LT(error.norm(), 0.002) << c.yaml;
      continue;
    }
    EXPECT_EQ(r.status, Status::kBadInput) << c.yaml << r.message;
    EXPECT_NE(r.message.find(c.reason), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("cannot tell whether a pallet is there"), std::string::npos);
    EXPECT_TRUE(r.pallets.empty());
  }
}

// A dim frame (the nominal scene at an eighth of its exposure, a mean grey level near the
// localizer's limit): the depth stage's growing step takes the face's faint crosses that agree
// within the noise (or, where enabled, its plane completion the faint parts of measured
// segments), and the pallet is found within the limits, by either of them alone. Without both (and
// without the later detections that do not need the depth stage) it cannot be decided (never
// no_pallet).
TEST(LocalizerTest, DimFaceIsFoundWithinTheLimits) {
  const RenderedFrame f =
      Render("base: short_nominal.yaml\nname: dim\nsensor: {exposure_ms: 1.0}\n", 5);
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort);
  const LocalizeResult r = Localizer(f.rig).Localize(f.left, f.right, PalletSide::kShort, expected);
  ExpectAccurate(f, r);
  LocalizerOptions off;
  off.face_template.photo_consistency_retry = false;
  off.alignment.detect_from_edges = false;
  LocalizerOptions completion_only = off, growing_only = off;
  completion_only.stereo.disparity.grow_noise_consistent = false;
  completion_only.stereo.disparity.completion.enabled = true;
  growing_only.stereo.disparity.completion.enabled = false;
  ExpectAccurate(
      f, Localizer(f.rig, completion_only).Localize(f.left, f.right, PalletSide::kShort, expected));
  ExpectAccurate(
      f, Localizer(f.rig, growing_only).Localize(f.left, f.right, PalletSide::kShort, expected));
  off.stereo.disparity.grow_noise_consistent = false;
  off.stereo.disparity.completion.enabled = false;
  const LocalizeResult without =
      Localizer(f.rig, off).Localize(f.left, f.right, PalletSide::kShort, expected);
  EXPECT_NE(without.status, Status::kFound) << without.message;
  EXPECT_NE(without.status, Status::kNoPallet) << without.message;
}

// A frame of the appearance suite (scenes/suites/appearance.yaml, long_appearance #38: faint
// grain, the face found by the photo-consistency retry) whose refinement took grain lines for the
// deck's edges: 8 mm off in y, a score of 0.30. Such a pose is never found, and where it is
// reported (here outside the envelope) its 1-sigma covers its error.
TEST(LocalizerTest, LowScorePoseCarriesTheCoarseUncertainty) {
  const RenderedFrame f = AppearanceFrame("long_nominal.yaml", 1412408984u, 1788361647u,
                                          {-18.48370987, 15.271387, 17.45449273}, 1.124487749);
  const LocalizeResult r =
      Localizer(f.rig).Localize(f.left, f.right, PalletSide::kLong,
                                DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kLong));
  EXPECT_NE(r.status, Status::kNoPallet) << r.message;
  if (r.status == Status::kFound) {
    ExpectAccurate(f, r);
  } else {
    // (This frame reports a pose; a change that drops it should look at this test again.)
    ASSERT_FALSE(r.pallets.empty()) << r.message;
    const PalletEstimate& p = r.pallets[0];
    const Eigen::Vector3d error =
        p.camera_from_pallet.translation() - f.camera_from_pallet.translation();
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(error(i)), 3 * p.sigma_position_m(i)) << "axis " << i << ": " << r.message;
    }
  }
}

// A painted face (one colour, a faint texture the depth stage measures on a few percent of the
// face): found from its outline and its pockets' edges in both images, within the limits. Without
// the detection from edges it cannot be decided (never no_pallet).
TEST(LocalizerTest, PaintedFaceIsFoundFromItsEdges) {
  const RenderedFrame f = Render("base: short_painted.yaml\n", 3);
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort);
  const LocalizeResult r = Localizer(f.rig).Localize(f.left, f.right, PalletSide::kShort, expected);
  ExpectAccurate(f, r);
  LocalizerOptions off;
  off.alignment.detect_from_edges = false;
  const LocalizeResult without =
      Localizer(f.rig, off).Localize(f.left, f.right, PalletSide::kShort, expected);
  EXPECT_NE(without.status, Status::kFound) << without.message;
  EXPECT_NE(without.status, Status::kNoPallet) << without.message;
}

// A very dim frame (mean grey level near 8 in the window, below the exposure limit of a frame
// without a face): the face is found from its edges all the same, within the limits, and the
// camera is still told to open up.
TEST(LocalizerTest, VeryDimFrameIsFoundFromItsEdges) {
  const RenderedFrame f =
      Render("base: short_nominal.yaml\nname: very_dim\nsensor: {exposure_ms: 0.6}\n", 5);
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort);
  const LocalizeResult r = Localizer(f.rig).Localize(f.left, f.right, PalletSide::kShort, expected);
  ExpectAccurate(f, r);
  EXPECT_TRUE(r.camera_hint.present);
  EXPECT_GT(r.camera_hint.exposure_factor, 1.0);
}

// The template's pose off by a board's height (the appearance suite, short_appearance #3 of the
// first full run: faint grain along the boards, no disparity on them): the edge alignment puts
// the pose back where the model's edges are, and the refinement from there is within the limits.
TEST(LocalizerTest, CoarsePoseOffInHeightIsAlignedOnTheEdges) {
  const RenderedFrame f = AppearanceFrame("short_nominal.yaml", 759632715u, 20286509u,
                                          {24.9487, -15.1007, -10.5941}, 0.66989);
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort);
  const LocalizeResult r = Localizer(f.rig).Localize(f.left, f.right, PalletSide::kShort, expected);
  ExpectAccurate(f, r);
  LocalizerOptions off;
  off.alignment.enabled = false;
  const LocalizeResult without =
      Localizer(f.rig, off).Localize(f.left, f.right, PalletSide::kShort, expected);
  EXPECT_NE(without.status, Status::kFound) << without.message;
}

// A face whose pockets are closed by flush boards, on a random appearance whose boards the depth
// stage did not measure (the appearance suite's negatives, short_fake_appearance #20 of a run that
// found it): without evidence of a void in the pockets it is never found.
TEST(LocalizerTest, FakeFaceWithUnmeasuredPocketsIsNotFound) {
  const RenderedFrame f = AppearanceFrame("short_fake_face.yaml", 584972275u, 725748199u,
                                          {-11.663, -18.876, -16.651}, -1.3924);
  const LocalizeResult r =
      Localizer(f.rig).Localize(f.left, f.right, PalletSide::kShort,
                                DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort));
  EXPECT_NE(r.status, Status::kFound) << r.message;
  EXPECT_NE(r.status, Status::kOutsideEnvelope) << r.message;
}

// Frames of the appearance suite's long side (scenes/suites/appearance.yaml, seed 15) that the
// last run of the suite did not find, each for its own reason.
RenderedFrame LongAppearanceFrame(uint64_t texture_seed, uint64_t noise_seed,
                                  const Eigen::Vector3d& offset_mm, double yaw_deg) {
  return AppearanceFrame("long_nominal.yaml", texture_seed, noise_seed, offset_mm, yaw_deg);
}
LocalizeResult LocalizeLong(const RenderedFrame& f, const LocalizerOptions& options = {}) {
  return Localizer(f.rig, options)
      .Localize(f.left, f.right, PalletSide::kLong,
                DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kLong));
}

// A dark plastic face at a mean grey level of 10 (long_appearance #62) whose pockets show the
// wall far behind, lit: the depth stage measured nothing. Found from its edges (each stretch of
// an edge with its own polarity in each image: what the pockets show changes along their edges),
// the pockets' voids shown by the images' disagreement through the face plane; without that
// test the frame cannot tell.
TEST(LocalizerTest, PocketsShowingALitWallBehindAreFound) {
  const RenderedFrame f =
      LongAppearanceFrame(1462656994u, 2066464246u, {-8.597, -3.560, -14.755}, 0.3041);
  ExpectAccurate(f, LocalizeLong(f));
  LocalizerOptions no_residual;
  no_residual.pocket_probe.void_min_residual_ratio = 1e9;
  const LocalizeResult without = LocalizeLong(f, no_residual);
  EXPECT_EQ(without.status, Status::kLowConfidence) << without.message;
  EXPECT_NE(without.message.find("shows no void"), std::string::npos) << without.message;
}

// A faint face turned by 2.85 deg (long_appearance #185): the detection from edges finds its yaw
// in fine steps (a yaw 0.5 deg off moves the long side's ends by about 2.4 px; with 2 deg coarse
// steps and no finer than 0.5 deg it was not found).
TEST(LocalizerTest, TurnedFaintFaceIsFoundAtItsYaw) {
  const RenderedFrame f =
      LongAppearanceFrame(382743909u, 1580381857u, {16.421, -18.716, -6.075}, 2.8548);
  ExpectAccurate(f, LocalizeLong(f));
}

// A faint face (long_appearance #21) that the template scored low, whose refined pose has every
// edge in both images: found, the images' edges standing for the template's score.
TEST(LocalizerTest, FaintFaceWithAllItsEdgesIsFound) {
  const RenderedFrame f =
      LongAppearanceFrame(934029444u, 1714626449u, {20.274, 17.813, 8.741}, -2.1770);
  ExpectAccurate(f, LocalizeLong(f));
}

// Seen obliquely, a block's own side face beside a pocket can be lit as brightly as its front
// (Blender's long side with grain along the boards): that pocket side edge shows no step. Here a
// long side whose faint deck boards run along the face (the depth stage measures little of them,
// so the template scores it low and the images' edges at the refined pose stand for the score)
// has the left pocket's outer side painted, in both images, with the block's last column, row by
// row. One pocket side edge may lack its step where the depth stage found the face; with every
// one needed the score stays low. Unpainted, the frame is found either way.
TEST(LocalizerTest, APocketSideEdgeWithoutAStepIsAllowed) {
  RenderedFrame f = Render(
      "base: long_nominal.yaml\n"
      "pallet: {position_mm: [12, -7, 1352], material: {type: wood, grain_contrast: 0.07, "
      "grain_stretch: 40, pore_contrast: 0, knots_per_m2: 0, block_face: end_grain}}\n");
  LocalizerOptions every_edge;
  every_edge.alignment.max_missing_pocket_side_edges = 0;
  ExpectAccurate(f, LocalizeLong(f, every_edge));
  const PocketTruth& pocket = f.pockets[0];
  const int top = static_cast<int>(std::ceil(pocket.bounding_box_px.y));
  const int bottom = static_cast<int>(pocket.bounding_box_px.br().y);
  const int edge = static_cast<int>(std::lround(pocket.bounding_box_px.x));
  const int width = 8;
  for (int v = top; v < bottom; ++v) {
    const float d = f.truth_disparity_px.at<float>(v, edge - 3);
    ASSERT_TRUE(std::isfinite(d));
    for (cv::Mat* image : {&f.left, &f.right}) {
      const int at = image == &f.left ? edge : static_cast<int>(std::lround(edge - d));
      const cv::Mat block_column = (*image)(cv::Rect(at - 1, v, 1, 1)).clone();
      for (int u = at; u < at + width; ++u) block_column.copyTo((*image)(cv::Rect(u, v, 1, 1)));
    }
  }
  ExpectAccurate(f, LocalizeLong(f));
  const LocalizeResult strict = LocalizeLong(f, every_edge);
  EXPECT_EQ(strict.status, Status::kLowConfidence) << strict.message;
  EXPECT_NE(strict.message.find("too uncertain"), std::string::npos) << strict.message;
}

// Stamped inner blocks seen through a pocket (long_appearance #56) agree with the face plane's
// disparity along their rows where the template's photo-consistency counted them: the pocket is
// judged by the depth stage's points and windows that agree uniquely, and it is open.
TEST(LocalizerTest, InnerBlocksSeenThroughAPocketDoNotBlockIt) {
  const RenderedFrame f =
      LongAppearanceFrame(882138649u, 1851913897u, {23.019, 3.431, -6.269}, -0.4561);
  const LocalizeResult r = LocalizeLong(f);
  ExpectAccurate(f, r);
  for (const PocketEstimate& p : r.pallets[0].pockets) EXPECT_FALSE(p.blocked);
}

// A dark plastic face turned by 2.8 deg (appearance seed 16, long_appearance #80, band-limited
// renderer): some model edges' points lie on other lines as a whole (the beam below, the
// pockets' floors), and with them the groups' scatter inflated the 1-sigma to 2.1 mm
// (low_confidence). Set aside edge by edge, the rest fixes the pose.
TEST(LocalizerTest, EdgesOnOtherLinesAreSetAside) {
  const RenderedFrame f =
      LongAppearanceFrame(315447820u, 1350597400u, {-2.466, 15.937, 1.244}, 2.7860);
  ExpectAccurate(f, LocalizeLong(f));
  LocalizerOptions keep_all;
  keep_all.refinement.max_rejected_edge_groups = 0;
  const LocalizeResult r = LocalizeLong(f, keep_all);
  EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
}

// A faint plastic face (appearance seed 16, short_appearance #75) whose only textured windows on
// the face plane are a handful (11) that the two images see differently: too few to say the face
// is not one plane. Found from its edges; with the test on any number of windows it is not.
TEST(LocalizerTest, AFewTexturedWindowsDoNotRejectAFace) {
  const RenderedFrame f = AppearanceFrame("short_nominal.yaml", 1774802852u, 655878309u,
                                          {20.085, 14.722, -0.758}, -0.2977);
  auto localize = [&f](const LocalizerOptions& options) {
    return Localizer(f.rig, options)
        .Localize(f.left, f.right, PalletSide::kShort,
                  DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort));
  };
  ExpectAccurate(f, localize(LocalizerOptions()));
  LocalizerOptions any_number;
  any_number.alignment.min_textured_windows = 0;
  EXPECT_NE(localize(any_number).status, Status::kFound);
}

TEST(LocalizerTest, OptionsAreChecked) {
  LocalizerOptions options;
  options.face_template.cell_mm = 0.0;
  EXPECT_THROW(Localizer(MakeRectifiedRig({1280, 720}, 700, 0.12), options), std::invalid_argument);
  options = LocalizerOptions();
  options.refinement.min_correlation_inflation = 0.5;
  EXPECT_THROW(Localizer(MakeRectifiedRig({1280, 720}, 700, 0.12), options), std::invalid_argument);
  options = LocalizerOptions();
  options.refinement.max_rejected_edge_groups = -1;
  EXPECT_THROW(Localizer(MakeRectifiedRig({1280, 720}, 700, 0.12), options), std::invalid_argument);
  options = LocalizerOptions();
  options.refinement.edge_group_max_offset_px = std::nan("");
  EXPECT_THROW(Localizer(MakeRectifiedRig({1280, 720}, 700, 0.12), options), std::invalid_argument);
  options = LocalizerOptions();
  options.alignment.min_textured_windows = -1;
  EXPECT_THROW(Localizer(MakeRectifiedRig({1280, 720}, 700, 0.12), options), std::invalid_argument);
  options = LocalizerOptions();
  options.alignment.max_missing_pocket_side_edges = -1;
  EXPECT_THROW(Localizer(MakeRectifiedRig({1280, 720}, 700, 0.12), options), std::invalid_argument);
}

}  // namespace
