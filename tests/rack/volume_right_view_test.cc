// The right camera's evidence against an object hiding in the left image's unseen pixels
// (src/rack/volume_right_view.h), on disparity maps made by hand: a camera of f = 700 px and a
// 120 mm baseline, a box whose front face is 1.6 m away, a 50 mm cube at that face in front of
// the image's centre (its disparity 52.5 px, its image 21.9 px across).
#include "../../src/rack/volume_right_view.h"

#include <gtest/gtest.h>

namespace pallet::volume_internal {
namespace {

constexpr double kFocalPx = 700, kBaselineM = 0.12;

Rectification MakeRectification() {
  Rectification r;
  r.P1 = cv::Matx34d(kFocalPx, 0, 640, 0, 0, kFocalPx, 360, 0, 0, 0, 1, 0);
  r.P2 = cv::Matx34d(kFocalPx, 0, 640, -kFocalPx * kBaselineM, 0, kFocalPx, 360, 0, 0, 0, 1, 0);
  return r;
}

struct Setting {
  RectifiedCamera cam{MakeRectification()};
  VolumeBox box;
  DisparityMap disparity;
  Setting() {
    box.camera_from_volume = Pose::Identity();
    box.camera_from_volume.translation() = Eigen::Vector3d(0, 0, 2.0);
    box.size_m = Eigen::Vector3d(0.8, 0.4, 0.8);
    disparity.roi_px = cv::Rect(400, 200, 500, 300);
  }
  // Every pixel measured at `background_px`, but those of columns [x0, x1) (full image) in rows
  // 320-400, which are not.
  void Fill(float background_px, int x0, int x1) {
    disparity.disparity_px = cv::Mat(disparity.roi_px.size(), CV_32F, cv::Scalar(background_px));
    disparity.valid = cv::Mat(disparity.roi_px.size(), CV_8U, cv::Scalar(255));
    const cv::Rect unseen(x0 - disparity.roi_px.x, 320 - disparity.roi_px.y, x1 - x0, 80);
    if (unseen.area() > 0) disparity.valid(unseen).setTo(0);
  }
  bool RulesOutTheCube() const {
    const RightView right(cam, box, disparity, 1, 7.0, 1.0);
    return right.RulesOut(-0.4, Eigen::Vector2d(640, 360), Eigen::Vector2d(0.05, 0.05));
  }
};

TEST(RightView, AFarWallMatchedWhereTheCubeWouldCoverTheRightImageRulesItOut) {
  Setting s;
  // A wall 3 m away (28 px): its pixels at columns 612-619 match where the cube's right image is
  // (columns 584-591, its face less 7 px); the left image's unseen patch (625-660) holds the
  // cube's image (629-651).
  s.Fill(28.0f, 625, 660);
  EXPECT_TRUE(s.RulesOutTheCube());
}

TEST(RightView, NothingMatchedWhereTheCubeWouldBeInTheRightImageRulesNothingOut) {
  Setting s;
  s.Fill(28.0f, 600, 700);  // the pixels that would land there are unseen too
  EXPECT_FALSE(s.RulesOutTheCube());
}

TEST(RightView, ASurfaceRightBehindTheCubeRulesNothingOut) {
  Setting s;
  s.Fill(52.0f, 0, 0);  // everything measured, half a pixel behind the cube's disparity
  EXPECT_FALSE(s.RulesOutTheCube());
  s.Fill(51.0f, 0, 0);  // 1.5 px behind: more than right_view_behind_px
  EXPECT_TRUE(s.RulesOutTheCube());
}

TEST(RightView, DisparitiesAPlaneGaveAreNotMatches) {
  Setting s;
  s.Fill(28.0f, 625, 660);
  s.disparity.completed = cv::Mat(s.disparity.roi_px.size(), CV_8U, cv::Scalar(255));
  EXPECT_FALSE(s.RulesOutTheCube());
}

TEST(RightView, ACubeBehindTheCameraOrBeyondTheImageIsNotRuledOut) {
  Setting s;
  s.Fill(28.0f, 625, 660);
  const RightView right(s.cam, s.box, s.disparity, 1, 7.0, 1.0);
  // A cross-section behind the camera (box depth -2.5 m is 0.5 m behind it).
  EXPECT_FALSE(right.RulesOut(-2.5, Eigen::Vector2d(640, 360), Eigen::Vector2d(0.05, 0.05)));
  // A cube whose right image lies left of every pixel the window's matches can land on.
  EXPECT_FALSE(right.RulesOut(-0.4, Eigen::Vector2d(-300, 360), Eigen::Vector2d(0.05, 0.05)));
}

}  // namespace
}  // namespace pallet::volume_internal
