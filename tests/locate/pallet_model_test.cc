// The pallet model is an input (SearchWindowOptions::model): the search window and every stage of
// the localizer take the pallet from the options, so another pallet of the EPAL's layout is a
// model, not a change of code.
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "pallet/locate/localizer.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

// A 1200 x 1000 mm pallet of the same layout (the ISO 1200 x 1000 size): its short side is
// 1000 mm wide.
std::shared_ptr<const EurPalletModel> WidePallet() {
  EpalDimensions d;
  d.width_mm = 1000.0;
  d.deck_boards_y_mm = {
      {0.0, 145.0}, {236.25, 336.25}, {427.5, 572.5}, {663.75, 763.75}, {855.0, 1000.0}};
  d.block_rows_y_mm = {{0.0, 100.0}, {427.5, 572.5}, {900.0, 1000.0}};
  d.bottom_boards_y_mm = d.block_rows_y_mm;
  return std::make_shared<const EurPalletModel>(d);
}

RenderedFrame NominalShortFrame() {
  return RenderStereoFrame(LoadScene(std::string(PALLET_SOURCE_DIR) + "/scenes/short_nominal.yaml"),
                           3);
}

TEST(PalletModel, SearchWindowIsSizedForTheModel) {
  const RenderedFrame frame = NominalShortFrame();
  const Rectification r = frame.rig.ComputeRectification();
  const Eigen::Vector3d expected(0.0, 0.0, 0.95);
  SearchWindowOptions standard, wide;
  wide.model = WidePallet();
  SearchWindow a, b;
  std::string error;
  ASSERT_TRUE(ComputeSearchWindow(standard, EnvelopeOptions(), r, frame.rig.image_size,
                                  PalletSide::kShort, expected, &a, &error))
      << error;
  ASSERT_TRUE(ComputeSearchWindow(wide, EnvelopeOptions(), r, frame.rig.image_size,
                                  PalletSide::kShort, expected, &b, &error))
      << error;
  // 200 mm wider at 0.95 m: about f * 0.2 / 0.95 pixels (the depth range widens it a little more).
  const double wider_px = r.FocalPx() * 0.2 / 0.95;
  EXPECT_GT(b.roi_px.width - a.roi_px.width, 0.9 * wider_px);
}

TEST(PalletModel, LocalizerSearchesTheModelItIsGiven) {
  const RenderedFrame frame = NominalShortFrame();
  LocalizerOptions options;
  const LocalizeResult by_default =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(by_default.status, Status::kFound) << by_default.message;

  // The standard model given explicitly: the same pose.
  options.stereo.window.model = std::make_shared<const EurPalletModel>(EpalDimensions());
  const LocalizeResult given =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(given.status, Status::kFound) << given.message;
  EXPECT_TRUE(given.pallets[0].camera_from_pallet.isApprox(by_default.pallets[0].camera_from_pallet,
                                                           1e-12));

  // A 1000 mm wide pallet is not what stands there (an 800 mm EPAL): its window is the wider
  // one, and the template on the depth stage's cloud turns the face down. (The detection from the
  // face's edges, for faces the depth stage did not measure, is off here: with it this frame is
  // taken for the wide pallet, docs/RESULTS.md; that is a weakness, not asserted here.)
  options.stereo.window.model = WidePallet();
  options.alignment.detect_from_edges = false;
  const LocalizeResult wide =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kShort);
  EXPECT_GT(wide.diagnostics.window.roi_px.width, by_default.diagnostics.window.roi_px.width);
  EXPECT_EQ(wide.status, Status::kNoPallet) << wide.message;
  EXPECT_NE(wide.message.find("template score"), std::string::npos) << wide.message;
}

}  // namespace
}  // namespace pallet
