// The right camera's evidence against an object hiding in the left image's unseen pixels
// (src/rack/volume_right_view.h), on disparity maps made by hand: a camera of f = 700 px and a
// 120 mm baseline, a box whose front face is 1.6 m away, a 50 mm cube at that face in front of
// the image's centre (its disparity 52.5 px, its image 21.9 px across).
#include "../../src/rack/volume_right_view.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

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

// The photometric test (PhotoTest) on images made by hand for the same setting: a wall 3 m away
// (28 px) whose texture (a spread of 1.5 grey levels over features of a few pixels) the depth
// stage left unmatched in rows 320-400, under noise of 1 grey level; the cube, when there, at the
// box's front (52.5 px) in front of the image's centre.
struct PhotoScene {
  cv::Mat left, right;
  cv::RNG rng{0x5eed};
  // A texture of `spread` grey levels over features of about 3 px.
  cv::Mat Texture(double spread) {
    cv::Mat t(720, 1400, CV_32F);
    rng.fill(t, cv::RNG::NORMAL, 0.0, 1.0);
    cv::GaussianBlur(t, t, cv::Size(0, 0), 1.5);
    cv::Scalar mean, sd;
    cv::meanStdDev(t, mean, sd);
    return (t - mean[0]) * (spread / sd[0]);
  }
  PhotoScene() {
    const cv::Mat wall = Texture(1.5);
    left = 60.0f + wall(cv::Rect(0, 0, 1280, 720));
    right = 60.0f + wall(cv::Rect(28, 0, 1280, 720));  // the right image's x sees the left's x + 28
  }
  // A cube at 52.5 px whose face (columns 629-651, rows 349-371) has `grey` and a texture of
  // `spread`, seen by both cameras (in the right image half a pixel between columns).
  void Cube(float grey, double spread) {
    const cv::Mat face = grey + Texture(spread);
    const cv::Rect in_left(629, 349, 23, 23), in_right = in_left - cv::Point(53, 0);
    face(in_left).copyTo(left(in_left));
    cv::Mat shifted = 0.5 * (face(in_left - cv::Point(1, 0)) + face(in_left));
    shifted.copyTo(right(in_right));
  }
  // A textured surface 80 px near (1.05 m) hiding the cube's right image (columns 570-605 of the
  // right image, 650-685 of the left).
  void Occluder() {
    const cv::Mat surface = 100.0f + Texture(5.0);
    surface(cv::Rect(650, 300, 36, 120)).copyTo(left(cv::Rect(650, 300, 36, 120)));
    surface(cv::Rect(650, 300, 36, 120)).copyTo(right(cv::Rect(570, 300, 36, 120)));
  }
  void Noise() {
    for (cv::Mat* m : {&left, &right}) {
      cv::Mat n(m->size(), CV_32F);
      rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
      *m += n;
    }
  }
  bool RulesOutTheCube(int max_tests = 2000) {
    Setting s;
    s.Fill(28.0f, 400, 900);  // rows 320-400 unmatched: the matches rule nothing out
    PhotoTest photo = PhotoTestFor(VolumeOptions());  // the shipped settings
    photo.left = left;
    photo.right = right;
    photo.rows = cv::Range(0, 720);
    photo.min_disparity_px = 20;
    photo.max_disparity_px = 90;
    photo.max_tests = max_tests;
    RightView view(s.cam, s.box, s.disparity, 1, 7.0, 1.0);
    if (view.RulesOut(-0.4, Eigen::Vector2d(640, 360), Eigen::Vector2d(0.05, 0.05))) {
      ADD_FAILURE() << "the matches alone ruled the cube out";
    }
    view.SetPhotoTest(&photo);
    return view.RulesOut(-0.4, Eigen::Vector2d(640, 360), Eigen::Vector2d(0.05, 0.05));
  }
};

TEST(RightViewPhoto, AFaintWallWhereTheCubeWouldBeRulesItOut) {
  PhotoScene scene;
  scene.Noise();
  EXPECT_TRUE(scene.RulesOutTheCube());
  EXPECT_FALSE(scene.RulesOutTheCube(0));  // no test left: the place stands
}

TEST(RightViewPhoto, ACubeWithoutTextureIsNeverRuledOut) {
  for (float grey : {60.0f, 90.0f, 20.0f}) {
    PhotoScene scene;
    scene.Cube(grey, 0.0);
    scene.Noise();
    EXPECT_FALSE(scene.RulesOutTheCube()) << grey;
  }
}

TEST(RightViewPhoto, ACubeWithTextureTooFaintToMatchIsNeverRuledOut) {
  for (double spread : {0.5, 1.5, 4.0}) {
    PhotoScene scene;
    scene.Cube(60.0f, spread);
    scene.Noise();
    EXPECT_FALSE(scene.RulesOutTheCube()) << spread;
  }
}

TEST(RightViewPhoto, ASurfaceHidingTheCubeFromTheRightCameraKeepsItsPlace) {
  PhotoScene scene;
  scene.Cube(60.0f, 0.0);
  scene.Occluder();
  scene.Noise();
  EXPECT_FALSE(scene.RulesOutTheCube());
}

TEST(RightViewPhoto, APlainWallRulesNothingOut) {
  PhotoScene scene;
  scene.left = cv::Mat(720, 1280, CV_32F, cv::Scalar(60));
  scene.right = scene.left.clone();
  scene.Noise();
  EXPECT_FALSE(scene.RulesOutTheCube());
}

}  // namespace
}  // namespace pallet::volume_internal
