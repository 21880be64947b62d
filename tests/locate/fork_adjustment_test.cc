// The fork adjustment: side shift, lift, travel and yaw against values computed by hand, and the
// localizer's own (LocalizerOptions::truck_from_camera) against the renderer's ground truth.
#include "pallet/locate/fork_adjustment.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "pallet/locate/localizer.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

// The camera 1.2 m behind the forks' reference point and 0.3 m above it, looking along the
// truck's x: camera z -> truck x, camera x (right) -> truck -y, camera y (down) -> truck -z.
Pose CameraOnTheTruck() {
  Pose truck_from_camera = Pose::Identity();
  truck_from_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  truck_from_camera.translation() << -1.2, 0.0, 0.3;
  return truck_from_camera;
}

Pose TurnedAboutCameraY(double degrees) {
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::AngleAxisd(degrees * M_PI / 180.0, Eigen::Vector3d::UnitY()).matrix();
  return pose;
}

TEST(ForkAdjustment, StraightAheadByHand) {
  // The pockets' entry 0.1 m right of the optical axis, 0.05 m above it, 1.5 m ahead: in the
  // truck frame (1.5 - 1.2, -0.1, 0.05 + 0.3) m.
  const ForkAdjustment f =
      ComputeForkAdjustment(CameraOnTheTruck(), Pose::Identity(), Eigen::Vector3d(0.1, -0.05, 1.5));
  EXPECT_NEAR(f.travel_mm, 300.0, 1e-9);
  EXPECT_NEAR(f.side_shift_mm, -100.0, 1e-9);
  EXPECT_NEAR(f.lift_mm, 350.0, 1e-9);
  EXPECT_NEAR(f.yaw_deg, 0.0, 1e-9);
}

TEST(ForkAdjustment, YawOfATurnedPallet) {
  // A pallet turned by +5 deg about the camera's y (down): its pockets run towards the camera's
  // right, (sin 5, 0, cos 5), which is the truck's (cos 5, -sin 5, 0): the forks turn 5 deg to
  // the right (negative about the truck's z, which points up).
  const Eigen::Vector3d entry(0.0, 0.0, 1.2);
  const ForkAdjustment f =
      ComputeForkAdjustment(CameraOnTheTruck(), TurnedAboutCameraY(5.0), entry);
  EXPECT_NEAR(f.yaw_deg, -5.0, 1e-9);
  EXPECT_NEAR(f.travel_mm, 0.0, 1e-9);
  EXPECT_NEAR(f.side_shift_mm, 0.0, 1e-9);
  EXPECT_NEAR(f.lift_mm, 300.0, 1e-9);
  EXPECT_NEAR(ComputeForkAdjustment(CameraOnTheTruck(), TurnedAboutCameraY(-2.0), entry).yaw_deg,
              2.0, 1e-9);
}

TEST(ForkAdjustment, CameraTurnedOnTheTruck) {
  // The camera itself turned 10 deg to the left on the truck (about the truck's z): a pallet
  // straight ahead of the camera is 10 deg to the left of the truck's x, and so are its pockets.
  Pose truck_from_camera = CameraOnTheTruck();
  truck_from_camera.linear() =
      Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).matrix() *
      truck_from_camera.linear();
  const ForkAdjustment f =
      ComputeForkAdjustment(truck_from_camera, Pose::Identity(), Eigen::Vector3d(0, 0, 2.0));
  EXPECT_NEAR(f.yaw_deg, 10.0, 1e-9);
  EXPECT_NEAR(f.travel_mm, 2000.0 * std::cos(10.0 * M_PI / 180.0) - 1200.0, 1e-9);
  EXPECT_NEAR(f.side_shift_mm, 2000.0 * std::sin(10.0 * M_PI / 180.0), 1e-9);
  EXPECT_NEAR(f.lift_mm, 300.0, 1e-9);
}

TEST(ForkAdjustment, LocalizerReportsItAgainstTheTruth) {
  const RenderedFrame frame = RenderStereoFrame(
      LoadScene(std::string(PALLET_SOURCE_DIR) + "/scenes/short_nominal.yaml"), 3);
  LocalizerOptions options;
  const LocalizeResult without =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(without.status, Status::kFound) << without.message;
  EXPECT_FALSE(without.pallets[0].fork_adjustment.has_value());

  options.truck_from_camera = CameraOnTheTruck();
  const LocalizeResult r =
      Localizer(frame.rig, options).Localize(frame.left, frame.right, PalletSide::kShort);
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  ASSERT_TRUE(r.pallets[0].fork_adjustment.has_value());
  const ForkAdjustment& f = *r.pallets[0].fork_adjustment;
  // The truth: the rendered pockets' centres and the rendered pose.
  const Eigen::Vector3d entry =
      (frame.pockets[0].center_in_camera + frame.pockets[1].center_in_camera) / 2;
  const ForkAdjustment truth =
      ComputeForkAdjustment(CameraOnTheTruck(), frame.camera_from_pallet, entry);
  EXPECT_NEAR(f.travel_mm, truth.travel_mm, 1.0);
  EXPECT_NEAR(f.side_shift_mm, truth.side_shift_mm, 1.0);
  EXPECT_NEAR(f.lift_mm, truth.lift_mm, 1.0);
  EXPECT_NEAR(f.yaw_deg, truth.yaw_deg, 0.1);
  // The pallet stands about 1.2 m ahead of the forks' reference point (the camera 1.2 m behind
  // it): the travel is the face's distance less 1.2 m.
  EXPECT_NEAR(f.travel_mm, entry.z() * 1000.0 - 1200.0, 1.0);
}

}  // namespace
}  // namespace pallet
