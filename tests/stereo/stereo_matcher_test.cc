// The depth stage against the renderer's ground truth: validity and accuracy on the face,
// sub-pixel bias over fractional disparities, pocket voids, raw and 16-bit input, bad input.
#include "pallet/stereo/stereo_matcher.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pallet/synth/renderer.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

RenderedFrame Render(const std::string& text, uint64_t seed = 1) {
  return RenderStereoFrame(ParseScene(text, "stereo_test.yaml", kScenes), seed);
}

struct FaceStats {
  int face = 0, valid = 0, within_1px = 0;
  double rms = 0, bias = 0;
  int pocket = 0, pocket_at_face = 0;
};

// Face: truth-labelled face pixels whose 3x3 neighbourhood is all face (the others mix face and
// background through the lens blur and the pixel's area). Pockets: pixels more than 2 px inside
// the pockets' image rectangles whose truth is more than 30 mm behind the face (the void, not the
// blocks' inner side faces that the camera sees in perspective near the face's depth).
FaceStats Measure(const RenderedFrame& frame, const StereoResult& r) {
  FaceStats s;
  const cv::Rect roi = r.window.roi_px;
  cv::Mat face = frame.truth_labels == static_cast<uint8_t>(SurfaceLabel::kPalletFace);
  cv::erode(face, face, cv::Mat::ones(3, 3, CV_8U));
  double sum = 0, sum2 = 0;
  for (int y = roi.y; y < roi.br().y; ++y) {
    for (int x = roi.x; x < roi.br().x; ++x) {
      if (!face.at<uint8_t>(y, x)) continue;
      ++s.face;
      const float d = r.disparity.disparity_px.at<float>(y - roi.y, x - roi.x);
      if (!std::isfinite(d)) continue;
      ++s.valid;
      const double e = d - frame.truth_disparity_px.at<float>(y, x);
      s.within_1px += std::abs(e) < 1.0;
      sum += e;
      sum2 += e * e;
    }
  }
  s.bias = sum / std::max(1, s.valid);
  s.rms = std::sqrt(sum2 / std::max(1, s.valid));
  const double fb = frame.rectification.FocalPx() * frame.rectification.BaselineM();
  const double face_z = frame.camera_from_pallet.translation().z();
  for (const PocketTruth& pocket : frame.pockets) {
    const cv::Rect2d& b = pocket.bounding_box_px;
    for (int y = static_cast<int>(std::ceil(b.y + 2)); y < b.br().y - 2; ++y) {
      for (int x = static_cast<int>(std::ceil(b.x + 2)); x < b.br().x - 2; ++x) {
        // A pocket pixel sees the void: more than 30 mm behind the face. (The pockets' side
        // walls, the blocks' inner faces, are seen in perspective near the face's depth.)
        if (!roi.contains({x, y}) || face.at<uint8_t>(y, x) ||
            !(frame.truth_depth_m.at<float>(y, x) > face_z + 0.030)) {
          continue;
        }
        ++s.pocket;
        const float d = r.disparity.disparity_px.at<float>(y - roi.y, x - roi.x);
        if (std::isfinite(d) && std::abs(fb / d - face_z) < 0.030) ++s.pocket_at_face;
      }
    }
  }
  return s;
}

StereoResult Match(const RenderedFrame& frame, PalletSide side, const StereoOptions& options = {}) {
  const StereoMatcher matcher(frame.rig, options);
  return matcher.Run(frame.left, frame.right, side,
                     DefaultExpectedFaceCenter(EnvelopeOptions(), side));
}

TEST(StereoMatcher, FaceDisparityIsValidAccurateAndUnbiasedOverFractionalDisparities) {
  // Face depths whose disparities (f B / z = 84000 / z px) have fractional parts spread over
  // [0, 1): 88.42, 88.14, 87.87, 87.59.
  for (const char* position : {"[0, 0, 950]", "[-12, 8, 953]", "[20, -15, 956]", "[5, 4, 959]"}) {
    SCOPED_TRACE(position);
    const RenderedFrame frame =
        Render(std::string("base: short_nominal.yaml\npallet: {position_mm: ") + position + "}\n");
    const StereoResult r = Match(frame, PalletSide::kShort);
    ASSERT_TRUE(r.ok) << r.message;
    const FaceStats s = Measure(frame, r);
    ASSERT_GT(s.face, 30000);
    EXPECT_GE(s.valid, 0.98 * s.face);
    EXPECT_GE(s.within_1px, 0.99 * s.valid);
    EXPECT_LE(std::abs(s.bias), 0.02);
    EXPECT_LE(s.rms, 0.10);
    ASSERT_GT(s.pocket, 15000);
    EXPECT_LE(s.pocket_at_face, 0.01 * s.pocket);
  }
}

TEST(StereoMatcher, LongSideAtHd1080) {
  const RenderedFrame frame =
      Render("base: long_nominal.yaml\npallet: {position_mm: [10, -6, 1357]}\n");
  const StereoResult r = Match(frame, PalletSide::kLong);
  ASSERT_TRUE(r.ok) << r.message;
  const FaceStats s = Measure(frame, r);
  EXPECT_GE(s.valid, 0.98 * s.face);
  EXPECT_GE(s.within_1px, 0.99 * s.valid);
  EXPECT_LE(std::abs(s.bias), 0.02);
  EXPECT_LE(s.pocket_at_face, 0.01 * s.pocket);
  EXPECT_LE(s.rms, 0.10);
}

// Plane completion on faces the matcher measures only in part (a dim exposure, grain along the
// boards): the completed pixels lie on the face within the accuracy of measured ones, they add
// to the valid share, and they do not fill the pockets. They are marked as completed and only
// where the map is valid.
TEST(StereoMatcher, PlaneCompletionAddsFacePixelsNotPockets) {
  StereoRig rig;
  for (const char* scene :
       {"base: short_nominal.yaml\nsensor: {exposure_ms: 1.0}\n",
        "base: short_nominal.yaml\nappearance: random\ntexture_seed: 300033\n",
        "base: long_nominal.yaml\nappearance: random\ntexture_seed: 300021\n"}) {
    SCOPED_TRACE(scene);
    const RenderedFrame frame = Render(scene, 7);
    rig = frame.rig;
    const PalletSide side = std::string(scene).find("long") != std::string::npos
                                ? PalletSide::kLong
                                : PalletSide::kShort;
    StereoOptions on;
    on.disparity.completion.enabled = true;
    const StereoResult measured = Match(frame, side), completed = Match(frame, side, on);
    ASSERT_TRUE(measured.ok) << measured.message;
    ASSERT_TRUE(completed.ok) << completed.message;
    const FaceStats before = Measure(frame, measured), after = Measure(frame, completed);
    const cv::Mat& marks = completed.disparity.completed;
    ASSERT_EQ(marks.size(), completed.disparity.valid.size());
    EXPECT_EQ(cv::countNonZero(marks & ~completed.disparity.valid), 0);
    // The completed face pixels alone, against the truth.
    const cv::Rect roi = completed.window.roi_px;
    int n = 0, within = 0;
    double sum2 = 0;
    for (int y = 0; y < marks.rows; ++y) {
      for (int x = 0; x < marks.cols; ++x) {
        if (!marks.at<uint8_t>(y, x) || frame.truth_labels.at<uint8_t>(y + roi.y, x + roi.x) !=
                                            static_cast<uint8_t>(SurfaceLabel::kPalletFace)) {
          continue;
        }
        const double e = completed.disparity.disparity_px.at<float>(y, x) -
                         frame.truth_disparity_px.at<float>(y + roi.y, x + roi.x);
        ++n;
        within += std::abs(e) < 0.5;
        sum2 += e * e;
      }
    }
    EXPECT_GE(after.valid - before.valid, 0.05 * before.face);
    EXPECT_GE(within, 0.9 * n);
    EXPECT_LE(std::sqrt(sum2 / std::max(1, n)), 0.3);
    EXPECT_LE(after.rms, before.rms + 0.01);
    EXPECT_LE(std::abs(after.bias), std::abs(before.bias) + 0.03);
    EXPECT_LE(after.pocket_at_face, 0.01 * after.pocket);
  }
  // Its options are checked.
  for (int i = 0; i < 4; ++i) {
    StereoOptions bad;
    SegmentCompletionOptions& c = bad.disparity.completion;
    c.enabled = true;
    if (i == 0) c.max_fill_distance_px = 0;
    if (i == 1) c.consistency_window_px = 4;
    if (i == 2) c.min_inlier_share = 1.5;
    if (i == 3) c.edge_noise_sigmas = std::nan("");
    EXPECT_THROW(StereoMatcher(rig, bad), std::invalid_argument) << i;
  }
}

// OpenCV's StereoBM (an option) matching every other row (another): the rows between take their
// neighbours' mean, and the refinement on every row keeps the face's accuracy.
TEST(StereoMatcher, MatchingEveryOtherRowKeepsTheFaceAccurate) {
  const RenderedFrame frame =
      Render("base: short_nominal.yaml\npallet: {position_mm: [-7, 5, 954]}\n");
  StereoOptions options;
  options.disparity.block_matching.match_row_step = 2;
  options.disparity.matcher = DisparityOptions::Matcher::kBlockMatching;
  const StereoResult r = Match(frame, PalletSide::kShort, options);
  ASSERT_TRUE(r.ok) << r.message;
  const FaceStats s = Measure(frame, r);
  ASSERT_GT(s.face, 30000);
  EXPECT_GE(s.valid, 0.98 * s.face);
  EXPECT_GE(s.within_1px, 0.99 * s.valid);
  EXPECT_LE(std::abs(s.bias), 0.02);
  EXPECT_LE(s.rms, 0.10);
  EXPECT_LE(s.pocket_at_face, 0.015 * s.pocket);
  options.disparity.block_matching.match_row_step = 3;
  EXPECT_THROW(StereoMatcher(frame.rig, options), std::invalid_argument);
  // Each matcher's settings are checked whichever matcher runs.
  options = StereoOptions();
  options.disparity.semi_global.p2_per_block_px = options.disparity.semi_global.p1_per_block_px;
  EXPECT_THROW(StereoMatcher(frame.rig, options), std::invalid_argument);
  options = StereoOptions();
  options.disparity.gradient_sad.min_texture_sobel_per_px = -1;
  EXPECT_THROW(StereoMatcher(frame.rig, options), std::invalid_argument);
  // The left-right check's tolerance is checked too (a negative one would keep no match).
  options = StereoOptions();
  options.disparity.left_right_max_diff_px = -1;
  EXPECT_THROW(StereoMatcher(frame.rig, options), std::invalid_argument);
}

// Block matching's parabola fit is drawn toward integer disparities; the tile-plane photometric
// refinement removes most of that bias.
TEST(StereoMatcher, RefinementRemovesTheBlockMatchersBias) {
  StereoOptions coarse;
  coarse.disparity.subpixel_refinement = false;
  double refined = 0, unrefined = 0;
  for (const char* position : {"[0, 0, 953]", "[0, 0, 957]"}) {
    const RenderedFrame frame =
        Render(std::string("base: short_nominal.yaml\npallet: {position_mm: ") + position + "}\n");
    refined += std::abs(Measure(frame, Match(frame, PalletSide::kShort)).bias);
    unrefined += std::abs(Measure(frame, Match(frame, PalletSide::kShort, coarse)).bias);
  }
  EXPECT_LT(refined, 0.6 * unrefined);
}

TEST(StereoMatcher, RawDistortedColourAnd16BitInput) {
  // Raw images of a ZED-like rig with lens distortion, rectified by the stage.
  const RenderedFrame raw = Render("base: short_raw_distorted.yaml\n");
  ASSERT_FALSE(raw.rig.IsRectified());
  const StereoResult r = Match(raw, PalletSide::kShort);
  ASSERT_TRUE(r.ok) << r.message;
  FaceStats s = Measure(raw, r);
  EXPECT_GE(s.valid, 0.95 * s.face);
  EXPECT_LE(std::abs(s.bias), 0.05);
  // Colour (the same grey in three channels) and a 12-bit sensor in 16-bit images.
  const RenderedFrame deep =
      Render("base: short_nominal.yaml\nsensor: {bit_depth: 12, system_gain_dn_per_e: 0.4}\n");
  ASSERT_EQ(deep.left.type(), CV_16U);
  s = Measure(deep, Match(deep, PalletSide::kShort));
  EXPECT_GE(s.valid, 0.98 * s.face);
  RenderedFrame colour = deep;
  cv::Mat left8, right8;
  deep.left.convertTo(left8, CV_8U, 1.0 / 16);
  deep.right.convertTo(right8, CV_8U, 1.0 / 16);
  cv::cvtColor(left8, colour.left, cv::COLOR_GRAY2BGR);
  cv::cvtColor(right8, colour.right, cv::COLOR_GRAY2BGR);
  s = Measure(colour, Match(colour, PalletSide::kShort));
  EXPECT_GE(s.valid, 0.98 * s.face);
}

TEST(StereoMatcher, SearchWindowHoldsEveryEnvelopeCorner) {
  const StereoRig rig = MakeRectifiedRig({1280, 720}, 700, 0.12);
  const Rectification rect = rig.ComputeRectification();
  SearchWindow window;
  std::string error;
  ASSERT_TRUE(ComputeSearchWindow({}, {}, rect, rig.image_size, PalletSide::kShort, {0, 0, 0.95},
                                  &window, &error))
      << error;
  const PalletFace& face = StandardEurPallet().Face(PalletSide::kShort);
  for (double x : {-0.030, 0.030}) {
    for (double y : {-0.020, 0.020}) {
      for (double z : {0.920, 0.980}) {
        for (double yaw : {-3.0, 3.0}) {
          const Pose pose =
              PoseFromMillimetresAndDegrees({x * 1000, y * 1000, z * 1000}, {yaw, 0, 0});
          for (double fx : {face.bounds.x_min, face.bounds.x_max}) {
            for (double fy : {face.bounds.y_min, face.bounds.y_max}) {
              const Eigen::Vector3d p = pose * Eigen::Vector3d(fx, fy, 0);
              const cv::Point2d uv(700 * p.x() / p.z() + rect.CxPx(),
                                   700 * p.y() / p.z() + rect.CyPx());
              EXPECT_TRUE(cv::Rect2d(window.roi_px).contains(uv));
              const double d = 700 * 0.12 / p.z();
              EXPECT_GE(d, window.min_disparity_px);
              EXPECT_LE(d, window.max_disparity_px);
            }
          }
        }
      }
    }
  }
}

// The message ComputeSearchWindow gives for a face expected at `expected` (empty when it fits).
std::string SearchWindowError(const SearchWindowOptions& options, const StereoRig& rig,
                              const Eigen::Vector3d& expected) {
  SearchWindow window;
  std::string error;
  const bool fits =
      ComputeSearchWindow(options, EnvelopeOptions(), rig.ComputeRectification(), rig.image_size,
                          PalletSide::kShort, expected, &window, &error);
  EXPECT_EQ(fits, error.empty()) << error;
  return error;
}

// Found by tests/fuzz/localize_fuzz.cc: a finite but far-off expected centre (or focal length)
// projected the window's corners beyond an int, and the conversion was undefined behaviour.
TEST(StereoMatcher, FuzzFarOffWindowIsOutsideTheImage) {
  const StereoRig rig = MakeRectifiedRig({1280, 720}, 700, 0.12);
  for (const Eigen::Vector3d& expected :
       {Eigen::Vector3d(1e30, 0, 0.95), Eigen::Vector3d(0, -1e30, 0.95),
        Eigen::Vector3d(-1e300, 1e300, 0.95)}) {
    EXPECT_NE(SearchWindowError({}, rig, expected).find("outside"), std::string::npos);
  }
  const StereoRig telephoto = MakeRectifiedRig({1280, 720}, 1e300, 0.12);
  EXPECT_NE(SearchWindowError({}, telephoto, {0, 0, 0.95}).find("outside"), std::string::npos);
}

// The work a frame asks for is bounded: a window of more than max_window_px pixels or a
// disparity range wider than max_disparity_range_px is bad input, not a frame that takes
// seconds; a region override far off any image is refused by the options' check.
TEST(StereoMatcher, WindowAndDisparityRangeBeyondTheLimitsAreBadInput) {
  const StereoRig big = MakeRectifiedRig({4000, 3000}, 3000, 0.12);  // a 2.3 Mpx window
  EXPECT_NE(SearchWindowError({}, big, {0, 0, 0.95}).find("max_window_px"), std::string::npos);
  SearchWindowOptions wide;
  wide.roi_override_px = cv::Rect(400, 200, 480, 160);
  wide.min_disparity_override_px = 10;
  wide.max_disparity_override_px = 100;
  const StereoRig rig = MakeRectifiedRig({1280, 720}, 700, 0.12);
  EXPECT_NE(SearchWindowError(wide, rig, {0, 0, 0.95}).find("max_disparity_range_px"),
            std::string::npos);
  wide.max_disparity_range_px = 128;
  EXPECT_EQ(SearchWindowError(wide, rig, {0, 0, 0.95}), "");
  SearchWindowOptions far;
  far.roi_override_px = cv::Rect(std::numeric_limits<int>::max() - 5, 0, 100, 100);
  EXPECT_THROW(far.Check(), std::invalid_argument);
}

TEST(StereoMatcher, BadInputGetsASpecificStatus) {
  const RenderedFrame frame = Render("base: short_nominal.yaml\ncamera: {supersampling: 1}\n");
  const StereoMatcher matcher(frame.rig, {});
  const Eigen::Vector3d expected(0, 0, 0.95);
  auto message = [&](const cv::Mat& l, const cv::Mat& r, const Eigen::Vector3d& e) {
    const StereoResult result = matcher.Run(l, r, PalletSide::kShort, e);
    EXPECT_FALSE(result.ok);
    return result.message;
  };
  cv::Mat small;
  cv::resize(frame.right, small, {640, 360});
  EXPECT_NE(message(frame.left, small, expected).find("right one is 640x360"), std::string::npos);
  cv::Mat left_small;
  cv::resize(frame.left, left_small, {640, 360});
  EXPECT_NE(message(left_small, small, expected).find("calibrated for 1280x720"),
            std::string::npos);
  EXPECT_NE(message(frame.left, frame.right, {3.0, 0, 0.95}).find("outside"), std::string::npos);
  EXPECT_NE(message(frame.left, frame.right, {0, 0, -0.5}).find("behind the camera"),
            std::string::npos);
  const cv::Mat black = cv::Mat::zeros(frame.left.size(), CV_8U);
  EXPECT_NE(message(black, black, expected).find("black"), std::string::npos);
  const cv::Mat grey(frame.left.size(), CV_8U, cv::Scalar(128));
  EXPECT_NE(message(grey, grey, expected).find("textureless"), std::string::npos);
  StereoOptions narrow;
  narrow.window.min_disparity_override_px = 60;
  narrow.window.max_disparity_override_px = 70;
  const StereoMatcher narrow_matcher(frame.rig, narrow);
  const StereoResult r = narrow_matcher.Run(frame.left, frame.right, PalletSide::kShort, expected);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("cannot hold the expected depth"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace pallet
