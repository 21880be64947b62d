// The face-template stage alone (locate::MatchFaceTemplate) against the renderer's truth: the
// coarse pose within a cell, the fills of a face, the other side's template, and a face moved in
// the envelope.
#include "pallet/locate/face_template.h"

#include <gtest/gtest.h>

#include "stage_frame.h"

namespace pallet {
namespace {

locate::FaceMatch Match(const testing::StageFrame& s, const PalletFace& face) {
  locate::Plane plane;
  std::string why;
  EXPECT_TRUE(locate::FitFacePlane(FacePlaneOptions(), s.stereo.cloud, s.stereo.window,
                                   s.face_pixels, &plane, &why))
      << why;
  const LocalizerOptions o;
  const Eigen::Vector3d expected = DefaultExpectedFaceCenter(o.envelope, s.frame.side);
  return locate::MatchFaceTemplate(o.face_template, o.plane, o.envelope, face, s.Camera(),
                                   s.stereo.cloud, plane, expected);
}

TEST(FaceTemplate, CoarsePoseWithinACellOfTheTruth) {
  const double cell_m = FaceTemplateOptions().cell_mm / 1000.0;
  for (const char* scene : {"short_nominal.yaml", "long_nominal.yaml", "short_corner_ppp.yaml",
                            "long_corner_mmm.yaml"}) {
    const testing::StageFrame s = testing::MakeStageFrame(scene);
    ASSERT_TRUE(s.stereo.ok) << scene << ": " << s.stereo.message;
    const locate::FaceMatch m = Match(s, s.Face());
    ASSERT_TRUE(m.matched) << scene << ": " << m.why;
    EXPECT_GT(m.score, 0.9) << scene;
    EXPECT_GT(m.block_fill, 0.9) << scene;
    EXPECT_GT(m.solid_fill, 0.9) << scene;
    EXPECT_LT(m.pocket_fill[0], 0.1) << scene;
    EXPECT_LT(m.pocket_fill[1], 0.1) << scene;
    EXPECT_FALSE(m.second_found) << scene;
    const Eigen::Vector3d error =
        m.camera_from_pallet.translation() - s.frame.camera_from_pallet.translation();
    EXPECT_LT(std::abs(error.x()), cell_m) << scene << " " << error.transpose();
    EXPECT_LT(std::abs(error.y()), cell_m) << scene << " " << error.transpose();
    EXPECT_LT(std::abs(error.z()), 0.003) << scene << " " << error.transpose();
  }
}

TEST(FaceTemplate, TheOtherSidesTemplateScoresLower) {
  for (const char* scene : {"short_nominal.yaml", "long_nominal.yaml"}) {
    const testing::StageFrame s = testing::MakeStageFrame(scene);
    const PalletSide other =
        s.frame.side == PalletSide::kShort ? PalletSide::kLong : PalletSide::kShort;
    const locate::FaceMatch own = Match(s, s.Face());
    const locate::FaceMatch turned = Match(s, StandardEurPallet().Face(other));
    ASSERT_TRUE(own.matched) << own.why;
    // Where the other side's template matches at all, its blocks are not on the face.
    if (turned.matched) {
      EXPECT_LT(turned.score, own.score - 0.2) << scene;
      EXPECT_LT(std::min(turned.block_fill, turned.solid_fill), FaceTemplateOptions().min_part_fill)
          << scene;
    }
  }
}

}  // namespace
}  // namespace pallet
