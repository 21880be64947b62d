// Chessboard stereo calibration on rendered 20-view sets of the ZED-like HD720 and HD1080 rigs
// (lens distortion and sensor noise on): the estimated rig against the true one, the check of a
// rig, and the expected failures.
#include "pallet/calib/stereo_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <thread>

#include "pallet/core/error.h"
#include "pallet/locate/localizer.h"
#include "pallet/synth/chessboard.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

const std::string kCalib = std::string(PALLET_SOURCE_DIR) + "/calib";

// The full run (PALLET_CALIB_FULL=1): views rendered with 3x3 supersampling and HD1080
// too; it takes minutes on two cores. The default run renders HD720 with 2x2 supersampling (on the
// rotated sample grid, as every chessboard render), whose aliasing alone moves the corners by
// about 0.08 px RMS; both runs hold the epipolar limit of 0.1 px.
bool FullRun() { return std::getenv("PALLET_CALIB_FULL") != nullptr; }
constexpr double kEpipolarLimitPx = 0.1;
// Tolerances on the intrinsics, in percent of the true value, over what the default run measures
// (focal lengths -0.08%, principal points within 0.03%). The principal point's matters most to the
// localizer: 0.05% of cx is 0.32 px, 0.46 mm sideways at 1 m.
constexpr double kFocalLimitPercent = 0.12;
constexpr double kPrincipalPointLimitPercent = 0.05;

// A board pose by where its centre appears in the left image (fractions of the width and
// height), its distance and its yaw/pitch/roll.
struct BoardPlacement {
  double u, v, distance_m, yaw_deg, pitch_deg, roll_deg;
};

// 20 placements: the image's corners and edges (tilted towards the centre), the centre near and
// far, and tilts up to about 35 degrees in every direction.
const std::vector<BoardPlacement> kPlacements = {
    {0.08, 0.10, 0.50, -25, 20, 5},   {0.92, 0.10, 0.50, 25, 20, -5},
    {0.08, 0.90, 0.50, -25, -20, 0},  {0.92, 0.90, 0.50, 25, -20, 5},
    {0.50, 0.06, 0.60, 0, 30, 0},     {0.50, 0.94, 0.60, 0, -30, 0},
    {0.04, 0.50, 0.60, -35, 0, 10},   {0.96, 0.50, 0.60, 35, 0, -10},
    {0.50, 0.50, 0.40, 0, 0, 0},      {0.50, 0.50, 1.00, 20, 20, 0},
    {0.30, 0.30, 0.80, -20, 15, 15},  {0.70, 0.30, 0.80, 20, 15, -15},
    {0.30, 0.70, 0.80, -20, -15, 0},  {0.70, 0.70, 0.80, 20, -15, 10},
    {0.50, 0.50, 0.70, 35, 0, 0},     {0.50, 0.50, 0.70, 0, 35, 0},
    {0.15, 0.50, 1.00, -25, -10, 90}, {0.85, 0.50, 1.00, 25, 10, 0},
    {0.50, 0.15, 0.90, 10, 30, -20},  {0.50, 0.85, 0.90, -10, -30, 20},
};

bool InsideImage(const StereoRig& rig, const ChessboardSpec& board, const Pose& left_from_board,
                 double margin_px) {
  const double sq = board.square_m, m = board.margin_m;
  const double w = (board.inner_corners_x + 1) * sq, h = (board.inner_corners_y + 1) * sq;
  std::vector<cv::Point3d> outline;
  for (int i = 0; i <= 8; ++i) {
    const double s = i / 8.0;
    for (const Eigen::Vector2d& p :
         {Eigen::Vector2d(s * (w + 2 * m), 0), Eigen::Vector2d(s * (w + 2 * m), h + 2 * m),
          Eigen::Vector2d(0, s * (h + 2 * m)), Eigen::Vector2d(w + 2 * m, s * (h + 2 * m))}) {
      const Eigen::Vector3d in_board(p.x() - sq - m, p.y() - sq - m, 0.0);
      const Eigen::Vector3d in_left = left_from_board * in_board;
      outline.emplace_back(in_left.x(), in_left.y(), in_left.z());
    }
  }
  for (int camera = 0; camera < 2; ++camera) {
    const CameraIntrinsics& intrinsics = camera == 0 ? rig.left : rig.right;
    cv::Vec3d rvec(0, 0, 0), tvec(0, 0, 0);
    if (camera == 1) {
      cv::Rodrigues(rig.R, rvec);
      tvec = rig.T;
    }
    std::vector<cv::Point2d> projected;
    cv::projectPoints(outline, rvec, tvec, intrinsics.K, intrinsics.distortion, projected);
    for (const cv::Point2d& p : projected) {
      if (p.x < margin_px || p.y < margin_px || p.x > rig.image_size.width - 1 - margin_px ||
          p.y > rig.image_size.height - 1 - margin_px) {
        return false;
      }
    }
  }
  return true;
}

// The pose of a placement, moved towards the image centre until the whole board (margin
// included) is in both images.
Pose PlaceBoard(const StereoRig& rig, const ChessboardSpec& board, const BoardPlacement& place) {
  const Eigen::Vector3d centre_in_board((board.inner_corners_x - 1) * board.square_m / 2,
                                        (board.inner_corners_y - 1) * board.square_m / 2, 0.0);
  const cv::Matx33d& K = rig.left.K;
  double u = place.u, v = place.v;
  Pose pose = Pose::Identity();
  for (int attempt = 0; attempt < 40; ++attempt) {
    const double x = (u * rig.image_size.width - K(0, 2)) / K(0, 0);
    const double y = (v * rig.image_size.height - K(1, 2)) / K(1, 1);
    const Eigen::Vector3d centre = Eigen::Vector3d(x, y, 1.0) * place.distance_m;
    pose = PoseFromMillimetresAndDegrees(Eigen::Vector3d::Zero(),
                                         {place.yaw_deg, place.pitch_deg, place.roll_deg});
    pose.translation() = centre - pose.linear() * centre_in_board;
    if (InsideImage(rig, board, pose, 8.0)) break;
    u = 0.5 + 0.95 * (u - 0.5);
    v = 0.5 + 0.95 * (v - 0.5);
  }
  return pose;
}

std::vector<CalibrationView> RenderViews(const StereoRig& rig, const ChessboardSpec& board,
                                         uint64_t seed) {
  ChessboardRenderOptions render;
  render.supersampling = FullRun() ? 3 : 2;
  // Two threads, each rendering every other view (the noise depends on the view index alone).
  std::vector<CalibrationView> views(kPlacements.size());
  auto render_views = [&](size_t first) {
    for (size_t i = first; i < kPlacements.size(); i += 2) {
      const StereoImages images = RenderChessboardView(
          rig, board, PlaceBoard(rig, board, kPlacements[i]), render, seed, static_cast<int>(i));
      char name[32];
      std::snprintf(name, sizeof(name), "view_%02zu", i);
      views[i] = {std::string(name) + "_left.png", std::string(name) + "_right.png", images.left,
                  images.right};
    }
  };
  std::thread other(render_views, 1);
  render_views(0);
  other.join();
  return views;
}

double RotationAngleDeg(const cv::Matx33d& a, const cv::Matx33d& b) {
  cv::Vec3d rvec;
  cv::Rodrigues(a * b.t(), rvec);
  return cv::norm(rvec) * 180.0 / CV_PI;
}

// The rendered sets, once for the whole program.
class StereoCalibrationTest : public ::testing::Test {
 protected:
  struct Set {
    StereoRig rig;
    std::vector<CalibrationView> views;
  };
  static const Set& GetSet(const std::string& rig_name) {
    static std::map<std::string, std::unique_ptr<Set>> sets;
    std::unique_ptr<Set>& set = sets[rig_name];
    if (!set) {
      const auto start = std::chrono::steady_clock::now();
      set = std::make_unique<Set>();
      set->rig = ReadStereoRig(kCalib + "/" + rig_name + ".yaml");
      set->views = RenderViews(set->rig, ChessboardSpec(), 11);
      std::printf("[ render   ] %s: %zu views in %.1f s\n", rig_name.c_str(), set->views.size(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    return *set;
  }

  // Calibrates a set and checks the result against the truth with the tolerances.
  static void ExpectAccurate(const std::string& rig_name, const StereoCalibrationOptions& options) {
    const Set& set = GetSet(rig_name);
    const auto start = std::chrono::steady_clock::now();
    const StereoCalibrationResult result = CalibrateStereo(options, set.views);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_TRUE(result.ok()) << result.message;
    const StereoRig& truth = set.rig;
    const StereoRig& rig = result.rig;
    const double rotation_deg = RotationAngleDeg(rig.R, truth.R);
    const double baseline_error_mm = (rig.BaselineM() - truth.BaselineM()) * 1e3;
    std::printf(
        "[ figures  ] %s model %s: %d/%zu views, rms %.4f px (left %.4f right %.4f), epipolar "
        "%.4f px, baseline %.4f mm (error %+.4f mm), rotation error %.5f deg, coverage %.2f edge "
        "%.2f, %.1f s\n",
        rig_name.c_str(),
        options.distortion_model == DistortionModel::kRational ? "rational" : "plumb-bob",
        result.used_views, set.views.size(), result.rms_px, result.left_rms_px, result.right_rms_px,
        result.epipolar_rms_px, rig.BaselineM() * 1e3, baseline_error_mm, rotation_deg,
        result.coverage.fraction, result.coverage.edge_fraction, seconds);
    for (int camera = 0; camera < 2; ++camera) {
      const cv::Matx33d& K = camera == 0 ? rig.left.K : rig.right.K;
      const cv::Matx33d& K_true = camera == 0 ? truth.left.K : truth.right.K;
      const char* names[] = {"fx", "fy", "cx", "cy"};
      const double est[] = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
      const double tru[] = {K_true(0, 0), K_true(1, 1), K_true(0, 2), K_true(1, 2)};
      std::printf("[ figures  ] %s %s:", rig_name.c_str(), camera == 0 ? "left " : "right");
      for (int i = 0; i < 4; ++i) {
        const double error_percent = 100.0 * (est[i] - tru[i]) / tru[i];
        std::printf(" %s %.3f (%+.4f%%)", names[i], est[i], error_percent);
        EXPECT_LE(std::abs(error_percent), i < 2 ? kFocalLimitPercent : kPrincipalPointLimitPercent)
            << names[i] << " camera " << camera;
      }
      std::printf("\n");
    }
    for (const std::string& warning : result.warnings) {
      std::printf("[ warning  ] %s\n", warning.c_str());
    }
    EXPECT_LE(result.rms_px, 0.2);
    EXPECT_LE(result.epipolar_rms_px, kEpipolarLimitPx);
    EXPECT_LE(std::abs(baseline_error_mm), 0.2);
    EXPECT_LE(rotation_deg, 0.02);
    EXPECT_EQ(result.views.size(), set.views.size());
    ::testing::Test::RecordProperty("rms_px", std::to_string(result.rms_px));
    ::testing::Test::RecordProperty("epipolar_rms_px", std::to_string(result.epipolar_rms_px));
    ::testing::Test::RecordProperty("baseline_error_mm", std::to_string(baseline_error_mm));
    ::testing::Test::RecordProperty("rotation_error_deg", std::to_string(rotation_deg));
  }
};

// The detected corners of every rendered view against the true rig's projection of the board's
// corners: no offset in x or y (a common one would go straight into the principal points) and a
// small scatter, in the views square to the image as well (rolls of 0 and 90 degrees), where a
// regular sample grid put them up to 0.25 px off.
TEST_F(StereoCalibrationTest, DetectedCornersMatchTheTrueProjection) {
  const Set& set = GetSet("zed_hd720");
  const ChessboardSpec board;
  const CornerDetectionOptions detection;
  const CalibrationBoard calibration_board;
  const std::vector<cv::Point3f> object = ChessboardCorners(board);
  double sum_x = 0.0, sum_y = 0.0, sum_squared = 0.0, worst_view_rms = 0.0;
  size_t count = 0;
  for (size_t i = 0; i < set.views.size(); ++i) {
    const Pose left_from_board = PlaceBoard(set.rig, board, kPlacements[i]);
    cv::Matx33d rotation;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rotation(r, c) = left_from_board.linear()(r, c);
    const Eigen::Vector3d t = left_from_board.translation();
    cv::Vec3d translation(t.x(), t.y(), t.z());
    for (int camera = 0; camera < 2; ++camera) {
      const CameraIntrinsics& intrinsics = camera == 0 ? set.rig.left : set.rig.right;
      cv::Matx33d camera_rotation = rotation;
      cv::Vec3d camera_translation = translation;
      if (camera == 1) {
        camera_rotation = set.rig.R * rotation;
        camera_translation = set.rig.R * translation + set.rig.T;
      }
      cv::Vec3d rvec;
      cv::Rodrigues(camera_rotation, rvec);
      std::vector<cv::Point2f> truth, found;
      cv::projectPoints(object, rvec, camera_translation, intrinsics.K, intrinsics.distortion,
                        truth);
      ASSERT_TRUE(FindBoardCorners(detection, calibration_board,
                                   camera == 0 ? set.views[i].left : set.views[i].right, &found))
          << "view " << i << " camera " << camera;
      // OpenCV may start the list at either end of the board.
      if (cv::norm(found.front() - truth.front()) > cv::norm(found.front() - truth.back())) {
        std::reverse(found.begin(), found.end());
      }
      double view_squared = 0.0;
      for (size_t k = 0; k < found.size(); ++k) {
        const cv::Point2f d = found[k] - truth[k];
        sum_x += d.x;
        sum_y += d.y;
        view_squared += d.dot(d);
      }
      sum_squared += view_squared;
      count += found.size();
      worst_view_rms = std::max(worst_view_rms, std::sqrt(view_squared / found.size()));
    }
  }
  const double mean_x = sum_x / count, mean_y = sum_y / count;
  const double rms = std::sqrt(sum_squared / count);
  std::printf(
      "[ figures  ] corners against the true projection: mean x %+.4f px, y %+.4f px, RMS %.4f "
      "px, worst view %.4f px\n",
      mean_x, mean_y, rms, worst_view_rms);
  EXPECT_LE(std::abs(mean_x), 0.01);
  EXPECT_LE(std::abs(mean_y), 0.01);
  EXPECT_LE(rms, 0.1);
  EXPECT_LE(worst_view_rms, 0.16);
}

TEST_F(StereoCalibrationTest, Hd720MeetsTheTolerances) {
  ExpectAccurate("zed_hd720", StereoCalibrationOptions());
}

TEST_F(StereoCalibrationTest, Hd1080MeetsTheTolerances) {
  if (!FullRun()) GTEST_SKIP() << "HD1080 renders for minutes; run with PALLET_CALIB_FULL=1";
  ExpectAccurate("zed_hd1080", StereoCalibrationOptions());
}

TEST_F(StereoCalibrationTest, RationalModelMeetsTheTolerances) {
  StereoCalibrationOptions options;
  options.distortion_model = DistortionModel::kRational;
  ExpectAccurate("zed_hd720", options);
}

// The rig from the 20 rendered views in place of the true one: the localizer on the nominal
// short side, rendered raw through the true rig (lens distortion, the cameras' rotation). Both
// poses are compared in the raw left camera's frame: each rig's rectified frame is that camera
// turned by its own R1. Issue 5 asks for at most 0.5 mm lost. It was 1.5 mm, sideways, while the
// chessboard renders sampled their pixels on a regular 2x2 grid: the corners of a board held
// square to the image were then up to 0.25 px off, which moved both principal points by -1.14 px.
// Now 0.25-0.41 mm, mostly depth from the focal lengths' -0.08%.
TEST_F(StereoCalibrationTest, LocalizerWithTheEstimatedRigLosesLittleAccuracy) {
  const Set& set = GetSet("zed_hd720");
  const StereoCalibrationResult calibrated = CalibrateStereo(StereoCalibrationOptions(), set.views);
  ASSERT_TRUE(calibrated.ok()) << calibrated.message;
  const Scene scene =
      LoadScene(std::string(PALLET_SOURCE_DIR) + "/scenes/short_raw_distorted.yaml");
  auto in_raw_left = [](const Rectification& rectification, const Eigen::Vector3d& p) {
    Eigen::Matrix3d r1;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) r1(r, c) = rectification.R1(r, c);
    return Eigen::Vector3d(r1.transpose() * p);
  };
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    const RenderedFrame frame = RenderStereoFrame(scene, seed);
    const Localizer with_truth(frame.rig), with_estimate(calibrated.rig);
    const LocalizeResult a = with_truth.Localize(frame.left, frame.right, PalletSide::kShort);
    const LocalizeResult b = with_estimate.Localize(frame.left, frame.right, PalletSide::kShort);
    ASSERT_EQ(a.status, Status::kFound) << a.message;
    ASSERT_EQ(b.status, Status::kFound) << b.message;
    const Eigen::Vector3d truth =
        in_raw_left(frame.rectification, frame.camera_from_pallet.translation());
    const double error_true =
        (in_raw_left(with_truth.rectification(), a.pallets[0].camera_from_pallet.translation()) -
         truth)
            .norm() *
        1e3;
    const double error_estimated =
        (in_raw_left(with_estimate.rectification(), b.pallets[0].camera_from_pallet.translation()) -
         truth)
            .norm() *
        1e3;
    const Eigen::Vector3d axes =
        (in_raw_left(with_estimate.rectification(), b.pallets[0].camera_from_pallet.translation()) -
         truth) *
        1e3;
    std::printf(
        "[ figures  ] localizer position error, true rig %.3f mm, estimated rig %.3f mm (x %+.3f "
        "y %+.3f z %+.3f)\n",
        error_true, error_estimated, axes.x(), axes.y(), axes.z());
    EXPECT_LE(error_estimated - error_true, 0.5);
  }
}

TEST_F(StereoCalibrationTest, FixedIntrinsicsKeepTheirValues) {
  const Set& set = GetSet("zed_hd720");
  StereoCalibrationOptions options;
  options.fix_intrinsics = true;
  options.fixed_intrinsics = set.rig;
  const StereoCalibrationResult result = CalibrateStereo(options, set.views);
  ASSERT_TRUE(result.ok()) << result.message;
  for (int i = 0; i < 9; ++i) EXPECT_EQ(result.rig.left.K.val[i], set.rig.left.K.val[i]);
  EXPECT_EQ(result.rig.right.distortion, set.rig.right.distortion);
  EXPECT_LE(std::abs(result.rig.BaselineM() - set.rig.BaselineM()) * 1e3, 0.2);
  EXPECT_LE(RotationAngleDeg(result.rig.R, set.rig.R), 0.02);
}

TEST_F(StereoCalibrationTest, CheckPassesTheTrueRigAndFailsAWrongBaseline) {
  const Set& set = GetSet("zed_hd720");
  // Fresh views: every other view of the set.
  std::vector<CalibrationView> views;
  for (size_t i = 1; i < set.views.size(); i += 2) views.push_back(set.views[i]);
  const CalibrationCheckOptions options;
  const CalibrationCheckResult good = CheckStereoCalibration(options, set.rig, views);
  ASSERT_TRUE(good.ok()) << good.message;
  StereoRig wrong = set.rig;
  wrong.T = wrong.T * 1.01;
  const CalibrationCheckResult bad = CheckStereoCalibration(options, wrong, views);
  ASSERT_TRUE(bad.ok()) << bad.message;
  std::printf(
      "[ figures  ] check true rig: epipolar %.4f px, square %.4f mm (%+.3f%%) %s; baseline +1%%: "
      "epipolar %.4f px, square %.4f mm (%+.3f%%) %s\n",
      good.epipolar_rms_px, good.measured_square_m * 1e3, good.scale_error_percent,
      good.passed ? "pass" : "fail", bad.epipolar_rms_px, bad.measured_square_m * 1e3,
      bad.scale_error_percent, bad.passed ? "pass" : "fail");
  EXPECT_TRUE(good.passed);
  EXPECT_FALSE(bad.passed);
  ASSERT_EQ(bad.failures.size(), 1u);
  EXPECT_NE(bad.failures[0].find("measure"), std::string::npos);
}

TEST_F(StereoCalibrationTest, ViewsWithoutTheBoardAreSkippedAndNamed) {
  const Set& set = GetSet("zed_hd720");
  std::vector<CalibrationView> views = set.views;
  views[3].right = cv::Mat(views[3].right.size(), views[3].right.type(), cv::Scalar(90));
  views[7].left = cv::Mat(views[7].left.size(), views[7].left.type(), cv::Scalar(20));
  const StereoCalibrationResult result = CalibrateStereo(StereoCalibrationOptions(), views);
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_FALSE(result.views[3].found_right);
  EXPECT_FALSE(result.views[3].used);
  EXPECT_FALSE(result.views[7].found_left);
  EXPECT_EQ(result.used_views, 18);
  bool named = false;
  for (const std::string& warning : result.warnings) {
    named |= warning.find("view_03_right.png") != std::string::npos &&
             warning.find("view_07_left.png") != std::string::npos;
  }
  EXPECT_TRUE(named);
}

// A detector that runs out of its time per image skips the image, and after max_timeouts such
// images without any board found the remaining views are not searched (a wrong --board made
// OpenCV take about a minute per view). A bound far below any search's time stands in for it.
TEST_F(StereoCalibrationTest, SlowDetectionIsBoundedPerImage) {
  const Set& set = GetSet("zed_hd720");
  StereoCalibrationOptions options;
  options.detection.max_seconds_per_image = 1e-9;
  const StereoCalibrationResult result = CalibrateStereo(options, set.views);
  EXPECT_EQ(result.status, CalibrationStatus::kTooFewViews);
  EXPECT_NE(result.message.find("views were skipped"), std::string::npos) << result.message;
  int searched = 0;
  for (const CalibrationViewResult& view : result.views) {
    EXPECT_TRUE(view.timed_out);
    EXPECT_FALSE(view.found_left || view.found_right);
    searched += view.timed_out ? 1 : 0;
  }
  EXPECT_EQ(searched, static_cast<int>(set.views.size()));
  StereoCalibrationOptions bad;
  bad.detection.max_timeouts = 0;
  EXPECT_THROW(bad.detection.Check(), std::invalid_argument);
}

TEST_F(StereoCalibrationTest, TooFewViewsIsAResult) {
  const Set& set = GetSet("zed_hd720");
  const std::vector<CalibrationView> views(set.views.begin(), set.views.begin() + 5);
  const StereoCalibrationResult result = CalibrateStereo(StereoCalibrationOptions(), views);
  EXPECT_EQ(result.status, CalibrationStatus::kTooFewViews);
  EXPECT_NE(result.message.find("5 of 5"), std::string::npos) << result.message;
}

TEST_F(StereoCalibrationTest, CentreOnlyViewsWarnAboutTheEdges) {
  const Set& set = GetSet("zed_hd720");
  std::vector<CalibrationView> views;
  for (int i : {8, 9, 10, 11, 12, 13, 14, 15}) views.push_back(set.views[i]);
  StereoCalibrationOptions options;
  options.min_views = 6;
  const StereoCalibrationResult result = CalibrateStereo(options, views);
  ASSERT_TRUE(result.ok()) << result.message;
  bool edges = false, few = false;
  for (const std::string& warning : result.warnings) {
    edges |= warning.find("edges") != std::string::npos;
    few |= warning.find("usable views") != std::string::npos;
  }
  EXPECT_TRUE(edges);
  EXPECT_TRUE(few);
  EXPECT_LT(result.coverage.edge_fraction, options.min_edge_coverage_fraction);
  EXPECT_EQ(result.coverage.left_picture.size(), set.rig.image_size);
}

TEST(StereoCalibration, RejectsMismatchedImagesAndBadOptions) {
  CalibrationView view{"a.png", "b.png", cv::Mat(720, 1280, CV_8U, cv::Scalar(0)),
                       cv::Mat(360, 640, CV_8U, cv::Scalar(0))};
  EXPECT_THROW(CalibrateStereo(StereoCalibrationOptions(), {view}), InputError);
  view.right = view.left.clone();
  CalibrationView other{"c.png", "d.png", cv::Mat(360, 640, CV_8U, cv::Scalar(0)),
                        cv::Mat(360, 640, CV_8U, cv::Scalar(0))};
  EXPECT_THROW(CalibrateStereo(StereoCalibrationOptions(), {view, other}), InputError);
  StereoCalibrationOptions options;
  options.board.inner_corners = cv::Size(1, 6);
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = StereoCalibrationOptions();
  options.min_views = 1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace pallet
