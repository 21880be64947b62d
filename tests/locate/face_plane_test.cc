// The face-plane stage alone (locate::FitFacePlane) against the renderer's truth: the plane of
// the face, nothing where no face is, and its options' checks.
#include "pallet/locate/face_plane.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "stage_frame.h"

namespace pallet {
namespace {

TEST(FacePlane, IsTheFaceOfTheTruth) {
  for (const char* scene : {"short_nominal.yaml", "long_nominal.yaml", "short_yaw_m3.yaml"}) {
    const testing::StageFrame s = testing::MakeStageFrame(scene);
    ASSERT_TRUE(s.stereo.ok) << scene << ": " << s.stereo.message;
    locate::Plane plane;
    std::string why;
    ASSERT_TRUE(locate::FitFacePlane(FacePlaneOptions(), s.stereo.cloud, s.stereo.window,
                                     s.face_pixels, &plane, &why))
        << scene << ": " << why;
    // The truth: the pallet frame's z axis (into the pallet) and its origin on the face (z = 0).
    const Eigen::Vector3d normal = s.frame.camera_from_pallet.linear().col(2);
    const double distance = normal.dot(s.frame.camera_from_pallet.translation());
    const double angle_deg = std::acos(std::min(1.0, plane.normal.dot(normal))) * 180.0 / M_PI;
    EXPECT_LT(angle_deg, 0.3) << scene;
    EXPECT_NEAR(plane.distance_m, distance, 0.002) << scene;
    // (inliers counts the face's pixels on the plane: nearly all of its solid parts.)
    EXPECT_GT(plane.inliers, 0.8 * s.face_pixels) << scene;
  }
}

TEST(FacePlane, NoFaceInAnEmptySlot) {
  const testing::StageFrame s = testing::MakeStageFrame("short_empty_slot.yaml");
  ASSERT_TRUE(s.stereo.ok) << s.stereo.message;
  locate::Plane plane;
  std::string why;
  EXPECT_FALSE(locate::FitFacePlane(FacePlaneOptions(), s.stereo.cloud, s.stereo.window,
                                    s.face_pixels, &plane, &why));
  EXPECT_FALSE(why.empty());
}

TEST(FacePlane, TooFewPointsForAFace) {
  const testing::StageFrame s = testing::MakeStageFrame("short_nominal.yaml");
  // A face needs more points on its plane than the whole face has.
  FacePlaneOptions options;
  options.min_face_share = 1.0;
  locate::Plane plane;
  std::string why;
  EXPECT_FALSE(locate::FitFacePlane(options, s.stereo.cloud, s.stereo.window, 4 * s.face_pixels,
                                    &plane, &why));
  EXPECT_FALSE(why.empty());
}

TEST(FacePlane, OptionsAreChecked) {
  EXPECT_NO_THROW(FacePlaneOptions().Check());
  FacePlaneOptions o;
  o.max_tilt_deg = 90;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = FacePlaneOptions();
  o.depth_tolerance_mm = -1;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = FacePlaneOptions();
  o.min_face_share = 1.5;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace pallet
