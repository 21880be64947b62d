// The renderer's ground truth against geometry computed independently here, and its images
// against the truth: a broken ray caster, projection, shading or noise model fails these.
#include "pallet/synth/renderer.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/synth/scene.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

Scene SceneFromText(const std::string& text) { return ParseScene(text, "test.yaml", kScenes); }

// The default scene with overrides.
Scene DefaultScene(const std::string& overrides = "") {
  return SceneFromText("base: short_nominal.yaml\n" + overrides);
}

uint8_t Label(const RenderedFrame& frame, int u, int v) {
  return frame.truth_labels.at<uint8_t>(v, u);
}

// The face plane in the camera frame: n . p = d.
struct Plane {
  Eigen::Vector3d n;
  double d;
};
Plane FacePlane(const Pose& camera_from_pallet) {
  const Eigen::Vector3d n = camera_from_pallet.linear().col(2);
  return {n, n.dot(camera_from_pallet.translation())};
}

TEST(Renderer, TruthDisparityIsFocalTimesBaselineOverDepth) {
  for (const char* yaw : {"0", "3"}) {
    const Scene scene =
        DefaultScene(std::string("pallet: {yaw_deg: ") + yaw + "}\ncamera: {supersampling: 1}\n");
    const RenderedFrame frame = RenderStereoFrame(scene, 1);
    const double f = frame.rectification.FocalPx();
    const double b = frame.rectification.BaselineM();
    EXPECT_NEAR(b, 0.12, 1e-12);
    const Plane plane = FacePlane(frame.camera_from_pallet);
    int face_pixels = 0;
    for (int v = 0; v < frame.truth_depth_m.rows; v += 7) {
      for (int u = 0; u < frame.truth_depth_m.cols; u += 7) {
        const float z = frame.truth_depth_m.at<float>(v, u);
        const float d = frame.truth_disparity_px.at<float>(v, u);
        ASSERT_TRUE(std::isfinite(z))
            << "the scene has a wall and a floor: every pixel sees something";
        EXPECT_NEAR(d, f * b / z, 1e-4 * d);
        if (Label(frame, u, v) != static_cast<uint8_t>(SurfaceLabel::kPalletFace)) continue;
        // The pixel's ray meets the face plane at the truth's depth.
        const Eigen::Vector3d ray((u - frame.rectification.CxPx()) / f,
                                  (v - frame.rectification.CyPx()) / f, 1.0);
        EXPECT_NEAR(z, plane.d / plane.n.dot(ray), 2e-6) << "at (" << u << ", " << v << ")";
        ++face_pixels;
      }
    }
    // The face covers about 590 x 106 px: about 1/49 of them are sampled, less the pockets.
    EXPECT_GT(face_pixels, 600) << "yaw " << yaw;
  }
}

TEST(Renderer, RayThroughEachPocketCentreMissesTheFrontParts) {
  for (const char* side : {"short", "long"}) {
    const std::string text =
        std::string(side) == "short"
            ? "pallet: {position_mm: [10, -5, 960]}\ncamera: {supersampling: 1}\n"
            : "rig: {width: 1920, height: 1080, focal_px: 1400, baseline_mm: 120}\n"
              "pallet: {side: long, position_mm: [-10, 8, 1340]}\ncamera: {supersampling: 1}\n"
              "neighbours: {offsets_mm: [-1300, 1300]}\n";
    const RenderedFrame frame = RenderStereoFrame(DefaultScene(text), 1);
    const double face_z = frame.camera_from_pallet.translation().z();
    for (const PocketTruth& pocket : frame.pockets) {
      const Eigen::Vector3d c = pocket.center_in_camera;
      const double f = frame.rectification.FocalPx();
      const int u = static_cast<int>(std::lround(f * c.x() / c.z() + frame.rectification.CxPx()));
      const int v = static_cast<int>(std::lround(f * c.y() / c.z() + frame.rectification.CyPx()));
      EXPECT_NE(Label(frame, u, v), static_cast<uint8_t>(SurfaceLabel::kPalletFace)) << side;
      // It passes the front blocks (145 mm deep) and the stringer boards' ends; further in, the
      // oblique ray may meet an inner block or the wall.
      EXPECT_GT(frame.truth_depth_m.at<float>(v, u), face_z + 0.145 + 0.05) << side;
      EXPECT_FALSE(pocket.blocked);
      // The pocket's image rectangle holds its centre.
      EXPECT_TRUE(pocket.bounding_box_px.contains(cv::Point2d(u, v)));
    }
  }
}

TEST(Renderer, ProjectedFaceCornersMatchTheTruth) {
  const Scene scene = DefaultScene(
      "pallet: {position_mm: [-20, 15, 935], yaw_deg: -2, pitch_deg: 1, roll_deg: 0.5}\n"
      "camera: {supersampling: 1}\n");
  const RenderedFrame frame = RenderStereoFrame(scene, 1);
  const PalletFace& face = StandardEurPallet().Face(PalletSide::kShort);
  // Project the model's corners with OpenCV, independently of the renderer's projection.
  std::vector<cv::Point3d> corners = {{face.bounds.x_min, face.bounds.y_min, 0},
                                      {face.bounds.x_max, face.bounds.y_min, 0},
                                      {face.bounds.x_max, face.bounds.y_max, 0},
                                      {face.bounds.x_min, face.bounds.y_max, 0}};
  cv::Mat r(3, 3, CV_64F), t(3, 1, CV_64F), rvec;
  for (int i = 0; i < 3; ++i) {
    t.at<double>(i) = frame.camera_from_pallet.translation()(i);
    for (int j = 0; j < 3; ++j) r.at<double>(i, j) = frame.camera_from_pallet.linear()(i, j);
  }
  cv::Rodrigues(r, rvec);
  const cv::Matx33d k = frame.rig.left.K;
  std::vector<cv::Point2d> projected;
  cv::projectPoints(corners, rvec, t, k, cv::noArray(), projected);
  // Each corner, and a pixel just inside it, is on the face; the pixel just outside is not.
  const cv::Point2d inward[4] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(frame.face_corners_px[i].x, projected[i].x, 1e-6);
    EXPECT_NEAR(frame.face_corners_px[i].y, projected[i].y, 1e-6);
    const cv::Point2d in = projected[i] + 2.0 * inward[i];
    const cv::Point2d out = projected[i] - 2.0 * inward[i];
    EXPECT_EQ(
        Label(frame, static_cast<int>(std::lround(in.x)), static_cast<int>(std::lround(in.y))),
        static_cast<uint8_t>(SurfaceLabel::kPalletFace))
        << "corner " << i;
    EXPECT_NE(
        Label(frame, static_cast<int>(std::lround(out.x)), static_cast<int>(std::lround(out.y))),
        static_cast<uint8_t>(SurfaceLabel::kPalletFace))
        << "corner " << i;
  }
}

// The face's interior: face pixels whose 5x5 neighbourhood is all face.
cv::Mat FaceInterior(const RenderedFrame& frame) {
  cv::Mat face = frame.truth_labels == static_cast<uint8_t>(SurfaceLabel::kPalletFace);
  cv::erode(face, face, cv::Mat::ones(5, 5, CV_8U));
  return face;
}

// Mean |left(u, v) - right(u - d, v)| over the mask, with bilinear sampling of the right image.
double MeanWarpDifference(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity,
                          const cv::Mat& mask) {
  cv::Mat map_x(left.size(), CV_32F), map_y(left.size(), CV_32F);
  for (int v = 0; v < left.rows; ++v) {
    for (int u = 0; u < left.cols; ++u) {
      const float d = disparity.at<float>(v, u);
      map_x.at<float>(v, u) = std::isfinite(d) ? u - d : -1.0f;
      map_y.at<float>(v, u) = static_cast<float>(v);
    }
  }
  cv::Mat warped, left_f, diff;
  right.convertTo(warped, CV_32F);
  cv::remap(warped, warped, map_x, map_y, cv::INTER_LINEAR);
  left.convertTo(left_f, CV_32F);
  cv::absdiff(left_f, warped, diff);
  return cv::mean(diff, mask)[0];
}

TEST(Renderer, RightImageWarpedByTruthDisparityReproducesTheLeftOnTheFace) {
  for (const char* pose : {"[0, 0, 950]", "[17, -9, 968]"}) {
    const Scene scene =
        DefaultScene(std::string("pallet: {position_mm: ") + pose + "}\nsensor: {noise: false}\n");
    const RenderedFrame frame = RenderStereoFrame(scene, 1);
    const cv::Mat interior = FaceInterior(frame);
    ASSERT_GT(cv::countNonZero(interior), 20000);
    const double difference =
        MeanWarpDifference(frame.left, frame.right, frame.truth_disparity_px, interior);
    EXPECT_LT(difference, 2.0) << pose;
    // The face is textured: a wrong disparity (off by 1 px) gives a much larger difference.
    cv::Mat shifted = frame.truth_disparity_px + 1.0f;
    EXPECT_GT(MeanWarpDifference(frame.left, frame.right, shifted, interior), 3 * difference);
  }
}

TEST(Renderer, RawDistortedImagesRectifyToTheRectifiedRender) {
  const std::string base = "rig: ../calib/zed_hd720.yaml\nsensor: {noise: false}\n";
  const RenderedFrame rectified = RenderStereoFrame(DefaultScene(base), 1);
  const RenderedFrame raw =
      RenderStereoFrame(DefaultScene(base + "camera: {raw_distorted: true}\n"), 1);
  ASSERT_FALSE(raw.rig.left.distortion.empty());
  // Rectify the raw pair with OpenCV's maps of the rig: it must reproduce the rectified render.
  const Rectification& rect = raw.rectification;
  const cv::Mat interior = FaceInterior(rectified);
  const cv::Mat* raws[2] = {&raw.left, &raw.right};
  const cv::Mat* expected[2] = {&rectified.left, &rectified.right};
  for (int i = 0; i < 2; ++i) {
    const CameraIntrinsics& camera = i == 0 ? raw.rig.left : raw.rig.right;
    cv::Mat map_x, map_y, remapped, diff;
    cv::initUndistortRectifyMap(camera.K, camera.distortion, i == 0 ? rect.R1 : rect.R2,
                                i == 0 ? rect.P1 : rect.P2, raw.rig.image_size, CV_32FC1, map_x,
                                map_y);
    cv::remap(*raws[i], remapped, map_x, map_y, cv::INTER_LINEAR);
    cv::absdiff(remapped, *expected[i], diff);
    // The right image's face is shifted by the disparity; the left's interior mask is close
    // enough for the right one after shifting by the face's disparity.
    cv::Mat mask = interior;
    if (i == 1) {
      const double d = cv::mean(rectified.truth_disparity_px, interior)[0];
      const cv::Matx23d shift(1, 0, -d, 0, 1, 0);
      cv::warpAffine(interior, mask, shift, interior.size(), cv::INTER_NEAREST);
      cv::erode(mask, mask, cv::Mat::ones(5, 5, CV_8U));
    }
    EXPECT_LT(cv::mean(diff, mask)[0], 3.0) << (i == 0 ? "left" : "right");
  }
  // The truth is on the same rectified grid either way.
  cv::Mat depth_diff;
  cv::absdiff(rectified.truth_depth_m, raw.truth_depth_m, depth_diff);
  double max_diff = 0;
  cv::minMaxLoc(depth_diff, nullptr, &max_diff, nullptr, nullptr, interior);
  EXPECT_LT(max_diff, 1e-6);
}

TEST(Renderer, SameSeedGivesIdenticalBytes) {
  const Scene scene = DefaultScene("camera: {supersampling: 1}\n");
  const RenderedFrame a = RenderStereoFrame(scene, 7, 0);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const RenderedFrame b = RenderStereoFrame(scene, 7, 0);
  cv::setNumThreads(threads);
  const RenderedFrame other_seed = RenderStereoFrame(scene, 8, 0);
  const RenderedFrame next_frame = RenderStereoFrame(scene, 7, 1);
  auto same = [](const cv::Mat& x, const cv::Mat& y) {
    return x.size() == y.size() && x.type() == y.type() &&
           std::equal(x.datastart, x.dataend, y.datastart);
  };
  EXPECT_TRUE(same(a.left, b.left));
  EXPECT_TRUE(same(a.right, b.right));
  EXPECT_TRUE(same(a.truth_depth_m, b.truth_depth_m));
  EXPECT_EQ(TruthJson(a), TruthJson(b));
  EXPECT_FALSE(same(a.left, other_seed.left));
  EXPECT_FALSE(same(a.left, next_frame.left));
  // Fresh noise, same scene: the truth does not change between frames.
  EXPECT_TRUE(same(a.truth_disparity_px, next_frame.truth_disparity_px));
  cv::Mat diff;
  cv::absdiff(a.left, next_frame.left, diff);
  EXPECT_LT(cv::mean(diff)[0], 4.0);
}

// A still scene's frames rendered together are the frames rendered one by one.
TEST(Renderer, StillFramesAreTheSingleFrames) {
  const Scene scene = DefaultScene("camera: {supersampling: 1}\n");
  const std::vector<RenderedFrame> still = RenderStillFrames(scene, {7, 9}, 3);
  ASSERT_EQ(still.size(), 2u);
  auto same = [](const cv::Mat& x, const cv::Mat& y) {
    return x.size() == y.size() && x.type() == y.type() &&
           std::equal(x.datastart, x.dataend, y.datastart);
  };
  for (int i = 0; i < 2; ++i) {
    const RenderedFrame single = RenderStereoFrame(scene, i == 0 ? 7 : 9, 3 + i);
    EXPECT_TRUE(same(still[i].left, single.left)) << i;
    EXPECT_TRUE(same(still[i].right, single.right)) << i;
    EXPECT_TRUE(same(still[i].truth_disparity_px, single.truth_disparity_px)) << i;
    EXPECT_EQ(TruthJson(still[i]), TruthJson(single)) << i;
  }
  EXPECT_FALSE(same(still[0].left, still[1].left));
}

TEST(Renderer, TruthJsonHoldsThePoseAndThePockets) {
  const Scene scene = DefaultScene(
      "pallet: {position_mm: [12, 0, 950], blocked_pockets: [right]}\ncamera: {supersampling: "
      "1}\n");
  const RenderedFrame frame = RenderStereoFrame(scene, 1);
  const std::string json = TruthJson(frame);
  EXPECT_NE(json.find("\"camera_from_pallet\": [[1, 0, 0, 0.012], [0, 1, 0, 0], [0, 0, 1, 0.95], "
                      "[0, 0, 0, 1]]"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"side\": \"short\""), std::string::npos);
  EXPECT_NE(json.find("\"width_mm\": 227.5"), std::string::npos);
  EXPECT_FALSE(frame.pockets[0].blocked);
  EXPECT_TRUE(frame.pockets[1].blocked);
  // The blocker stands 100 mm behind the face in the right pocket.
  const cv::Point2d c = (frame.pockets[1].corners_px[0] + frame.pockets[1].corners_px[2]) / 2;
  EXPECT_NEAR(frame.truth_depth_m.at<float>(static_cast<int>(c.y), static_cast<int>(c.x)), 1.05,
              1e-4);
}

}  // namespace
}  // namespace pallet
