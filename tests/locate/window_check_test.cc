// no_pallet only when the frame can show that the slot is empty (issue 16): faulty cameras get
// bad_input with the fault named, a face the depth stage could not measure low_confidence, and an
// empty slot whose background was measured stays no_pallet.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pallet/locate/localizer.h"
#include "pallet/locate/report.h"
#include "pallet/stereo/stereo_matcher.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

RenderedFrame Render(const std::string& text) {
  return RenderStereoFrame(ParseScene(text, "window_check_test.yaml", kScenes), 11);
}

const RenderedFrame& Nominal() {
  static const RenderedFrame frame = Render("base: short_nominal.yaml\n");
  return frame;
}

LocalizeResult Locate(const RenderedFrame& frame, const cv::Mat& left, const cv::Mat& right) {
  const Localizer localizer(frame.rig);
  return localizer.Localize(left, right, PalletSide::kShort);
}

bool Says(const LocalizeResult& r, const std::string& text) {
  return r.message.find(text) != std::string::npos;
}

TEST(WindowCheck, SwappedImagesAreBadInput) {
  const RenderedFrame& f = Nominal();
  const LocalizeResult r = Locate(f, f.right, f.left);
  EXPECT_EQ(r.status, Status::kBadInput) << r.message;
  EXPECT_TRUE(Says(r, "swapped")) << r.message;
  EXPECT_TRUE(r.pallets.empty());
  EXPECT_GT(r.window_check.fault_negative, r.window_check.fault_matched / 2);
}

TEST(WindowCheck, OneImageTwiceIsBadInput) {
  const RenderedFrame& f = Nominal();
  const LocalizeResult r = Locate(f, f.left, f.left);
  EXPECT_EQ(r.status, Status::kBadInput) << r.message;
  EXPECT_TRUE(Says(r, "same image")) << r.message;
}

TEST(WindowCheck, DeadRightCameraIsBadInput) {
  const RenderedFrame& f = Nominal();
  const double full = f.right.depth() == CV_16U ? 65535 : 255;
  cv::Mat black = cv::Mat::zeros(f.right.size(), f.right.type());
  cv::Mat white(f.right.size(), f.right.type(), cv::Scalar(full));
  cv::Mat noise(f.right.size(), f.right.type());
  cv::randu(noise, 0, full);
  for (const cv::Mat& right : {black, white}) {
    const LocalizeResult r = Locate(f, f.left, right);
    EXPECT_EQ(r.status, Status::kBadInput) << r.message;
    EXPECT_TRUE(Says(r, "right image is blank")) << r.message;
  }
  const LocalizeResult r = Locate(f, f.left, noise);
  EXPECT_EQ(r.status, Status::kBadInput) << r.message;
  EXPECT_TRUE(Says(r, "does not show what the left one shows")) << r.message;
}

cv::Mat ShiftedDown(const cv::Mat& image, double rows) {
  cv::Mat shifted;
  cv::warpAffine(image, shifted, cv::Matx23d(1, 0, 0, 0, 1, rows), image.size(), cv::INTER_LINEAR,
                 cv::BORDER_REPLICATE);
  return shifted;
}

TEST(WindowCheck, VerticallyMisalignedRigAsksForRecalibration) {
  const RenderedFrame& f = Nominal();
  for (double rows : {-2.0, 1.2}) {
    const LocalizeResult r = Locate(f, f.left, ShiftedDown(f.right, rows));
    ASSERT_EQ(r.status, Status::kBadInput) << rows << ": " << r.message;
    EXPECT_TRUE(Says(r, "recalibrate")) << r.message;
    EXPECT_NEAR(r.window_check.row_offset_px, rows, 0.25) << r.message;
  }
}

TEST(WindowCheck, SmallRowOffsetIsStillFound) {
  const RenderedFrame& f = Nominal();
  const LocalizeResult r = Locate(f, f.left, ShiftedDown(f.right, 0.3));
  EXPECT_EQ(r.status, Status::kFound) << r.message;
}

TEST(WindowCheck, EmptySlotWithMeasuredBackgroundIsNoPallet) {
  const RenderedFrame f = Render("base: short_empty_slot.yaml\n");
  const LocalizeResult r = Locate(f, f.left, f.right);
  ASSERT_EQ(r.status, Status::kNoPallet) << r.message;
  ASSERT_TRUE(r.window_check.ran);
  EXPECT_GE(r.window_check.measured_share, LocalizerOptions().window_check.min_measured_share);
  // Seen through the slot: the back wall, farther than the window's depths.
  EXPECT_GT(r.window_check.matched_farther, r.window_check.samples / 4);
  EXPECT_NE(LocalizeJson(r, nullptr).find("\"window_check\""), std::string::npos);
}

TEST(WindowCheck, UnmeasuredFaceCannotTell) {
  // A face in flat paint: the depth stage measures its edges only. Whatever it is, it is not
  // the empty slot; before a flat wall too, though nothing behind its pockets can be measured:
  // its pockets' edges are there.
  for (const char* text : {"base: short_textureless.yaml\n",
                           "base: short_textureless.yaml\n"
                           "rack: {wall_material: {type: textureless, albedo: 0.5}}\n"}) {
    const RenderedFrame f = Render(text);
    const LocalizeResult r = Locate(f, f.left, f.right);
    EXPECT_NE(r.status, Status::kNoPallet) << text << r.message;
    if (r.status != Status::kFound) {
      EXPECT_EQ(r.status, Status::kLowConfidence) << text << r.message;
      EXPECT_TRUE(Says(r, "cannot tell")) << r.message;
      EXPECT_LT(r.window_check.measured_share, LocalizerOptions().window_check.min_measured_share);
      EXPECT_FALSE(r.window_check.ruled_out_by_edges);
    }
  }
}

// An empty slot before a wall without texture: the wall cannot be measured, but a face there,
// however faint, would show its pockets' edges; the image shows none, so the slot is empty. Not
// looking at the edges, the same frame cannot tell.
TEST(WindowCheck, EmptySlotBeforeAFlatWallIsNoPalletByTheMissingPocketEdges) {
  const RenderedFrame f = Render(
      "base: short_empty_slot.yaml\n"
      "rack: {wall_material: {type: textureless, albedo: 0.5}}\n");
  const LocalizeResult r = Locate(f, f.left, f.right);
  ASSERT_EQ(r.status, Status::kNoPallet) << r.message;
  ASSERT_TRUE(r.window_check.ran);
  EXPECT_TRUE(r.window_check.ruled_out_by_edges);
  EXPECT_GE(r.window_check.pocket_edges_seen, 0);
  EXPECT_LE(r.window_check.pocket_edges_seen,
            LocalizerOptions().window_check.max_pocket_edges_seen);
  EXPECT_GT(r.window_check.textureless_share, 0.1);

  LocalizerOptions without;
  without.window_check.use_pocket_edges = false;
  const LocalizeResult w = Localizer(f.rig, without).Localize(f.left, f.right, PalletSide::kShort);
  EXPECT_EQ(w.status, Status::kLowConfidence) << w.message;
  EXPECT_TRUE(Says(w, "cannot tell")) << w.message;
}

// A face with one block hidden in the left image (a cable down the lens): the block is not on the
// face plane, but nothing was seen behind it either. That does not show the slot empty.
TEST(WindowCheck, FaceWithAHiddenBlockCannotTell) {
  const RenderedFrame& f = Nominal();
  cv::Mat left = f.left.clone();
  // The middle block: around the face's centre, on the optical axis.
  const int u = static_cast<int>(std::lround(f.rectification.CxPx()));
  cv::line(left, {u, 0}, {u + 10, left.rows - 1}, cv::Scalar(12), 70);
  const LocalizeResult r = Locate(f, left, f.right);
  EXPECT_NE(r.status, Status::kNoPallet) << r.message;
  if (r.status != Status::kFound) {
    EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
    EXPECT_TRUE(Says(r, "cannot tell")) << r.message;
  }
  // Taking a part that was not measured for a missing one, the same frame is no_pallet.
  LocalizerOptions any;
  any.face_template.min_missing_seen_share = 0.0;
  const LocalizeResult w = Localizer(f.rig, any).Localize(left, f.right, PalletSide::kShort);
  EXPECT_EQ(w.status, Status::kNoPallet) << w.message;
}

// The detection's block evidence: blocks the depth stage left invalid get the disparity of their
// confident match, which agrees with the truth; blocks it measured keep its disparities.
TEST(WindowCheck, BlockEvidenceFillsLostBlocksWithTheirTrueDisparity) {
  const RenderedFrame& f = Nominal();
  const StereoMatcher matcher(f.rig, StereoOptions());
  const StereoResult s =
      matcher.Run(f.left, f.right, PalletSide::kShort,
                  DefaultExpectedFaceCenter(EnvelopeOptions(), PalletSide::kShort));
  ASSERT_TRUE(s.ok) << s.message;
  // Lose the depth stage's disparities on the left block's face (as a faint texture would).
  cv::Mat lost = s.disparity.disparity_px.clone();
  const cv::Rect roi = s.window.roi_px;
  const cv::Mat labels = f.truth_labels(roi);
  int removed = 0;
  for (int y = 0; y < lost.rows; ++y) {
    for (int x = 0; x < lost.cols / 3; ++x) {
      if (labels.at<uint8_t>(y, x) == static_cast<uint8_t>(SurfaceLabel::kPalletFace)) {
        lost.at<float>(y, x) = std::nanf("");
        ++removed;
      }
    }
  }
  ASSERT_GT(removed, 1000);
  const WindowCheckOptions o;
  int rescued = 0;
  const cv::Mat filled = BlockMatchedDisparity(o, s.left_rectified, s.right_rectified, s.rows_read,
                                               1.0, s.window, lost, &rescued);
  EXPECT_GT(rescued, 10);
  int compared = 0, close = 0;
  for (int y = 0; y < lost.rows; ++y) {
    for (int x = 0; x < lost.cols; ++x) {
      const float before = s.disparity.disparity_px.at<float>(y, x);
      if (std::isfinite(lost.at<float>(y, x))) {
        // Measured pixels are kept as they were.
        ASSERT_EQ(filled.at<float>(y, x), before);
        continue;
      }
      const float truth = f.truth_disparity_px(roi).at<float>(y, x);
      if (!std::isfinite(filled.at<float>(y, x)) || !std::isfinite(truth) ||
          labels.at<uint8_t>(y, x) != static_cast<uint8_t>(SurfaceLabel::kPalletFace)) {
        continue;
      }
      ++compared;
      close += std::abs(filled.at<float>(y, x) - truth) < 0.5 ? 1 : 0;
    }
  }
  EXPECT_GT(compared, removed / 2);
  EXPECT_GT(close, 0.95 * compared);
}

TEST(WindowCheck, OptionsAreChecked) {
  EXPECT_NO_THROW(WindowCheckOptions().Check());
  WindowCheckOptions o;
  o.block_px = 14;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = WindowCheckOptions();
  o.min_measured_share = 1.5;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = WindowCheckOptions();
  o.max_row_offset_px = 5;  // beyond the row search
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = WindowCheckOptions();
  o.min_pocket_edge_step_grey = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = WindowCheckOptions();
  o.max_pocket_edges_seen = 6;  // every edge seen would still pass as none
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = WindowCheckOptions();
  o.pocket_edge_span_share = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  LocalizerOptions lo;
  lo.window_check.max_cost_ratio = 0;
  EXPECT_THROW(lo.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace pallet
