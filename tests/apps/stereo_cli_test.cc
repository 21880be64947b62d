// `pallet stereo` end to end: the files it writes for a rendered scene, exit codes and messages
// for bad input and usage errors.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/core/stereo_rig.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

#include "run_pallet.h"

namespace {

namespace fs = std::filesystem;
const std::string kSource = PALLET_SOURCE_DIR;

using Result = pallet::testing::ProgramResult;
using pallet::testing::JsonNumbers;
using pallet::testing::ReadText;
using pallet::testing::RunPallet;

// The nominal short side (HD720, f = 700 px, B = 120 mm, face at 950 mm) is rendered once for
// the suite and written as left.png, right.png and rig.yaml.
class StereoCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_dir_ = new fs::path(fs::temp_directory_path() /
                              ("pallet_stereo_cli_test_scene_" + std::to_string(getpid())));
    fs::remove_all(*scene_dir_);
    const pallet::Scene scene = pallet::ParseScene(
        "base: " + kSource + "/scenes/short_nominal.yaml\n", "stereo_cli_test", kSource);
    frame_ = new pallet::RenderedFrame(pallet::RenderStereoFrame(scene, 7));
    pallet::WriteRenderedFrame(*frame_, scene_dir_->string());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*scene_dir_);
    delete scene_dir_;
    delete frame_;
  }
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pallet_stereo_cli_test_" + std::to_string(getpid()) + "_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static std::string Scene(const std::string& name) { return (*scene_dir_ / name).string(); }
  std::string Out() const { return (dir_ / "out").string(); }
  std::string PairArgs() const {
    return "--rig " + Scene("rig.yaml") + " --left " + Scene("left.png") + " --right " +
           Scene("right.png");
  }

  static fs::path* scene_dir_;
  static pallet::RenderedFrame* frame_;
  fs::path dir_;
};

fs::path* StereoCliTest::scene_dir_ = nullptr;
pallet::RenderedFrame* StereoCliTest::frame_ = nullptr;

// Depends on the StereoMatcher (src/stereo/stereo_matcher.cc, disparity.cc, search_window.cc),
// written alongside this test: it passes once the matcher computes the window's disparity.
TEST_F(StereoCliTest, WritesDisparityCloudAndReportForARenderedFrame) {
  const Result result = RunPallet("stereo " + PairArgs() + " --out " + Out());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  for (const char* file :
       {"disparity.tiff", "disparity.png", "cloud.ply", "cloud.pcd", "stereo.json"}) {
    EXPECT_TRUE(fs::exists(fs::path(Out()) / file)) << file;
  }
  EXPECT_NE(result.output.find("window"), std::string::npos) << result.output;

  const cv::Mat disparity =
      cv::imread((fs::path(Out()) / "disparity.tiff").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(disparity.type(), CV_32F);
  ASSERT_EQ(disparity.size(), frame_->left.size());

  // The image centre sees the middle block of the face at 950 mm: d = f B / z = 88.42 px.
  const double expected_px = 700.0 * 0.12 / 0.95;
  const cv::Point centre(disparity.cols / 2, disparity.rows / 2);
  const float at_centre = disparity.at<float>(centre);
  ASSERT_TRUE(std::isfinite(at_centre));
  EXPECT_NEAR(at_centre, expected_px, 0.5);

  const std::string json = ReadText(fs::path(Out()) / "stereo.json");
  EXPECT_NE(json.find("\"status\": \"ok\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"total\""), std::string::npos) << json;
  const std::vector<double> roi = JsonNumbers(json, "roi_px");
  ASSERT_EQ(roi.size(), 4u) << json;
  const cv::Rect window(static_cast<int>(roi[0]), static_cast<int>(roi[1]),
                        static_cast<int>(roi[2]), static_cast<int>(roi[3]));
  EXPECT_TRUE(window.contains(centre));
  int finite_inside = 0, finite_outside = 0;
  for (int r = 0; r < disparity.rows; ++r) {
    for (int c = 0; c < disparity.cols; ++c) {
      if (!std::isfinite(disparity.at<float>(r, c))) continue;
      (window.contains(cv::Point(c, r)) ? finite_inside : finite_outside)++;
    }
  }
  EXPECT_EQ(finite_outside, 0);
  EXPECT_GT(finite_inside, window.area() / 4);

  const std::string ply = ReadText(fs::path(Out()) / "cloud.ply");
  EXPECT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  const std::string pcd = ReadText(fs::path(Out()) / "cloud.pcd");
  EXPECT_NE(pcd.find("\nWIDTH " + std::to_string(window.width) + "\n"), std::string::npos);
  EXPECT_NE(pcd.find("\nHEIGHT " + std::to_string(window.height) + "\n"), std::string::npos);
}

TEST_F(StereoCliTest, MissingImageExitsWithOneNamingIt) {
  const std::string missing = (dir_ / "nope.png").string();
  const Result result = RunPallet("stereo --rig " + Scene("rig.yaml") + " --left " + missing +
                                  " --right " + Scene("right.png") + " --out " + Out());
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("pallet stereo: "), std::string::npos) << result.output;
  EXPECT_NE(result.output.find(missing), std::string::npos) << result.output;
}

TEST_F(StereoCliTest, ViewsOfDifferentSizesExitWithOne) {
  cv::Mat small;
  cv::resize(frame_->right, small, cv::Size(640, 360));
  const std::string right = (dir_ / "small_right.png").string();
  ASSERT_TRUE(cv::imwrite(right, small));
  const Result result = RunPallet("stereo --rig " + Scene("rig.yaml") + " --left " +
                                  Scene("left.png") + " --right " + right + " --out " + Out());
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find(right), std::string::npos) << result.output;
}

TEST_F(StereoCliTest, RigForAnotherImageSizeExitsWithOne) {
  const std::string rig = (dir_ / "rig_640.yaml").string();
  pallet::WriteStereoRig(rig, pallet::MakeRectifiedRig(cv::Size(640, 360), 350.0, 0.12));
  const Result result = RunPallet("stereo --rig " + rig + " --left " + Scene("left.png") +
                                  " --right " + Scene("right.png") + " --out " + Out());
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find(rig), std::string::npos) << result.output;
}

TEST_F(StereoCliTest, SideBySideFrameOfOddWidthExitsWithOne) {
  cv::Mat frame;
  cv::hconcat(std::vector<cv::Mat>{frame_->left, frame_->right, frame_->right.col(0)}, frame);
  const std::string sbs = (dir_ / "odd_sbs.png").string();
  ASSERT_TRUE(cv::imwrite(sbs, frame));
  const Result result =
      RunPallet("stereo --rig " + Scene("rig.yaml") + " --sbs " + sbs + " --out " + Out());
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("odd"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find(sbs), std::string::npos) << result.output;
}

TEST_F(StereoCliTest, UsageErrorsExitWithTwo) {
  const std::string rig = " --rig " + Scene("rig.yaml");
  const std::string pair = " --left " + Scene("left.png") + " --right " + Scene("right.png");
  const std::string out = " --out " + Out();
  const std::vector<std::string> cases = {
      "stereo",
      "stereo" + pair + out,                                        // no --rig
      "stereo" + rig + pair,                                        // no --out
      "stereo" + rig + out,                                         // neither pair nor --sbs
      "stereo" + rig + pair + " --sbs " + Scene("left.png") + out,  // both
      "stereo" + rig + " --left " + Scene("left.png") + out,        // --left without --right
      "stereo" + rig + pair + out + " --side middle",
      "stereo" + rig + pair + out + " --expect-mm 1,2",
      "stereo" + rig + pair + out + " --expect-mm 1,2,3,4",
      "stereo" + rig + pair + out + " --expect-mm 0,0,nan",
      "stereo" + rig + pair + out + " --expect-mm 0,0,950mm",
      "stereo" + rig + pair + out + " --bogus 1",
      "stereo" + rig + pair + out + " extra",
  };
  for (const std::string& arguments : cases) {
    const Result result = RunPallet(arguments);
    EXPECT_EQ(result.exit_code, 2) << arguments << "\n" << result.output;
    EXPECT_NE(result.output.find("usage: pallet stereo"), std::string::npos) << arguments;
  }
  EXPECT_FALSE(fs::exists(Out()));
}

}  // namespace
