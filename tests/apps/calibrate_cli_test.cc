// `pallet calibrate` end to end on chessboard views written as PNGs (a 640x360 rig made from the
// HD720 one, to keep the rendering short): the rig and the report it writes, --check, --sbs,
// and the exit codes and messages for bad input and usage errors.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pallet/core/stereo_rig.h"
#include "pallet/synth/chessboard.h"
#include "run_pallet.h"

namespace {

namespace fs = std::filesystem;
using pallet::testing::ReadText;
using pallet::testing::RunPallet;

// The number after `"key": ` in a JSON text.
double JsonNumber(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return NAN;
  return std::stod(json.substr(at + key.size() + 4));
}

pallet::StereoRig SmallRig() {
  pallet::StereoRig rig =
      pallet::ReadStereoRig(std::string(PALLET_SOURCE_DIR) + "/calib/zed_hd720.yaml");
  for (cv::Matx33d* K : {&rig.left.K, &rig.right.K}) {
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 3; ++j) (*K)(i, j) *= 0.5;
    }
  }
  rig.image_size = cv::Size(640, 360);
  return rig;
}

// 12 board poses over the image of the small rig: centre of the board in the left camera (m)
// and yaw/pitch/roll (degrees, turned towards the camera).
struct Placement {
  double x, y, z, yaw, pitch, roll;
};
const std::vector<Placement> kPlacements = {
    {-0.30, -0.17, 0.55, -20, 15, 0}, {0.22, -0.17, 0.55, 20, 15, 5},
    {-0.30, 0.12, 0.55, -20, -15, 0}, {0.22, 0.12, 0.55, 20, -15, -5},
    {-0.05, 0.0, 0.40, 0, 0, 0},      {-0.05, 0.0, 0.70, 30, 0, 0},
    {-0.05, 0.0, 0.70, 0, 30, 0},     {-0.35, -0.03, 0.60, -30, 0, 10},
    {0.27, -0.03, 0.60, 30, 0, -10},  {-0.05, -0.20, 0.60, 0, 25, 0},
    {-0.05, 0.15, 0.60, 0, -25, 0},   {-0.05, 0.0, 0.55, -25, 20, 15},
};

class CalibrateCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("pallet_calibrate_cli_test_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_ / "pairs");
    fs::create_directories(*dir_ / "sbs");
    const pallet::StereoRig rig = SmallRig();
    pallet::WriteStereoRig((*dir_ / "true_rig.yaml").string(), rig);
    pallet::StereoRig wrong = rig;
    wrong.T = wrong.T * 1.01;
    pallet::WriteStereoRig((*dir_ / "wrong_rig.yaml").string(), wrong);
    const pallet::ChessboardSpec board;
    const Eigen::Vector3d centre_in_board((board.inner_corners_x - 1) * board.square_m / 2,
                                          (board.inner_corners_y - 1) * board.square_m / 2, 0.0);
    pallet::ChessboardRenderOptions options;
    options.supersampling = 2;
    auto render = [&](size_t first) {
      for (size_t i = first; i < kPlacements.size(); i += 2) {
        const Placement& p = kPlacements[i];
        pallet::Pose pose = pallet::PoseFromMillimetresAndDegrees(Eigen::Vector3d::Zero(),
                                                                  {p.yaw, p.pitch, p.roll});
        pose.translation() = Eigen::Vector3d(p.x, p.y, p.z) - pose.linear() * centre_in_board;
        const pallet::StereoImages images =
            pallet::RenderChessboardView(rig, board, pose, options, 5, static_cast<int>(i));
        char name[32];
        std::snprintf(name, sizeof(name), "%02zu.png", i);
        cv::imwrite((*dir_ / "pairs" / ("left_" + std::string(name))).string(), images.left);
        cv::imwrite((*dir_ / "pairs" / ("right_" + std::string(name))).string(), images.right);
        cv::Mat sbs;
        cv::hconcat(images.left, images.right, sbs);
        cv::imwrite((*dir_ / "sbs" / ("frame_" + std::string(name))).string(), sbs);
      }
    };
    std::thread other(render, 1);
    render(0);
    other.join();
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override {
    work_ = *dir_ / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(work_);
  }

  static std::string Path(const std::string& name) { return (*dir_ / name).string(); }
  static std::string PairArgs(const std::string& pairs = "pairs") {
    return "--left '" + Path(pairs) + "/left_*.png' --right '" + Path(pairs) +
           "/right_*.png' --board 9x6 --square-mm 25";
  }
  // A copy of the pairs folder for a test to spoil.
  std::string CopyPairs() const {
    const fs::path copy = work_ / "pairs";
    fs::copy(*dir_ / "pairs", copy);
    return copy.string();
  }
  std::string CopyArgs(const std::string& pairs) const {
    return "--left '" + pairs + "/left_*.png' --right '" + pairs +
           "/right_*.png' --board 9x6 --square-mm 25";
  }

  static fs::path* dir_;
  fs::path work_;
};
fs::path* CalibrateCliTest::dir_ = nullptr;

TEST_F(CalibrateCliTest, CalibratesWritesTheRigTheReportAndThePictures) {
  const std::string rig_path = (work_ / "rig.yaml").string();
  const std::string report_path = (work_ / "report.json").string();
  const auto result = RunPallet("calibrate " + PairArgs() + " --out " + rig_path + " --report " +
                                report_path + " --pictures " + (work_ / "pictures").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  std::printf("%s", result.output.c_str());
  const pallet::StereoRig rig = pallet::ReadStereoRig(rig_path);
  const pallet::StereoRig truth = SmallRig();
  EXPECT_NEAR(rig.BaselineM(), truth.BaselineM(), 0.5e-3);
  EXPECT_NEAR(rig.left.K(0, 0), truth.left.K(0, 0), 0.005 * truth.left.K(0, 0));
  const std::string report = ReadText(report_path);
  EXPECT_LT(JsonNumber(report, "rms_px"), 0.3);
  EXPECT_LT(JsonNumber(report, "epipolar_rms_px"), 0.3);
  EXPECT_NEAR(JsonNumber(report, "baseline_mm"), truth.BaselineM() * 1e3, 0.5);
  EXPECT_NE(report.find("\"views\": ["), std::string::npos);
  EXPECT_NE(report.find("\"left\": \"left_00.png\""), std::string::npos);
  EXPECT_NE(report.find("\"used\": true"), std::string::npos);
  EXPECT_TRUE(fs::exists(work_ / "pictures" / "coverage_left.png"));
  EXPECT_TRUE(fs::exists(work_ / "pictures" / "coverage_right.png"));
}

TEST_F(CalibrateCliTest, SideBySideFramesGiveTheSameRig) {
  const std::string rig_path = (work_ / "rig.yaml").string();
  const auto result = RunPallet("calibrate --sbs '" + Path("sbs") +
                                "/frame_*.png' --board 9x6 --square-mm 25 --out " + rig_path);
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NEAR(pallet::ReadStereoRig(rig_path).BaselineM(), SmallRig().BaselineM(), 0.5e-3);
}

TEST_F(CalibrateCliTest, CheckPassesTheTrueRigAndFailsAWrongBaseline) {
  const auto good = RunPallet("calibrate --check " + Path("true_rig.yaml") + " " + PairArgs());
  EXPECT_EQ(good.exit_code, 0) << good.output;
  EXPECT_NE(good.output.find("PASS"), std::string::npos) << good.output;
  const std::string report = (work_ / "check.json").string();
  const auto bad = RunPallet("calibrate --check " + Path("wrong_rig.yaml") + " " + PairArgs() +
                             " --report " + report);
  EXPECT_EQ(bad.exit_code, 3) << bad.output;
  EXPECT_NE(bad.output.find("FAIL"), std::string::npos) << bad.output;
  EXPECT_NEAR(JsonNumber(ReadText(report), "scale_error_percent"), 1.0, 0.3);
  std::printf("%s%s", good.output.c_str(), bad.output.c_str());
}

TEST_F(CalibrateCliTest, AViewWithoutTheBoardIsSkippedAndNamed) {
  const std::string pairs = CopyPairs();
  const cv::Mat blank(360, 640, CV_8U, cv::Scalar(30));
  cv::imwrite(pairs + "/right_03.png", blank);
  const auto result =
      RunPallet("calibrate " + CopyArgs(pairs) + " --out " + (work_ / "rig.yaml").string());
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("right_03.png"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("not found"), std::string::npos) << result.output;
}

TEST_F(CalibrateCliTest, TooFewUsableViewsIsAClearError) {
  const auto result = RunPallet("calibrate " + PairArgs() + " --min-views 13 --out " +
                                (work_ / "rig.yaml").string());
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("needs at least 13"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(work_ / "rig.yaml"));
}

TEST_F(CalibrateCliTest, BadInputGetsASpecificMessage) {
  {  // left and right lists of different length
    const std::string pairs = CopyPairs();
    fs::remove(pairs + "/right_05.png");
    const auto result =
        RunPallet("calibrate " + CopyArgs(pairs) + " --out " + (work_ / "rig.yaml").string());
    EXPECT_EQ(result.exit_code, 1) << result.output;
    EXPECT_NE(result.output.find("--left matches 12 files but --right 11"), std::string::npos)
        << result.output;
  }
  {  // an image of another size
    const std::string pairs = (work_ / "sized").string();
    fs::copy(*dir_ / "pairs", pairs);
    cv::imwrite(pairs + "/left_02.png", cv::Mat(300, 400, CV_8U, cv::Scalar(0)));
    const auto result =
        RunPallet("calibrate " + CopyArgs(pairs) + " --out " + (work_ / "rig.yaml").string());
    EXPECT_EQ(result.exit_code, 1) << result.output;
    EXPECT_NE(result.output.find("left_02.png is 400x300"), std::string::npos) << result.output;
  }
  {  // an unreadable image
    const std::string pairs = (work_ / "broken").string();
    fs::copy(*dir_ / "pairs", pairs);
    std::ofstream(pairs + "/left_04.png") << "not a png";
    const auto result =
        RunPallet("calibrate " + CopyArgs(pairs) + " --out " + (work_ / "rig.yaml").string());
    EXPECT_EQ(result.exit_code, 1) << result.output;
    EXPECT_NE(result.output.find("left_04.png"), std::string::npos) << result.output;
  }
  {  // a pattern that matches nothing; the report says so (no earlier report stays there)
    std::ofstream(work_ / "stale_report.json") << "{\"status\": \"ok\"}\n";
    const auto result = RunPallet(
        "calibrate --left '" + Path("pairs") + "/nothing_*.png' --right '" + Path("pairs") +
        "/right_*.png' --board 9x6 --square-mm 25 --out " + (work_ / "rig.yaml").string() +
        " --report " + (work_ / "stale_report.json").string());
    EXPECT_EQ(result.exit_code, 1) << result.output;
    EXPECT_NE(result.output.find("no file matches"), std::string::npos) << result.output;
    const std::string report = ReadText((work_ / "stale_report.json").string());
    EXPECT_NE(report.find("\"status\": \"bad_input\""), std::string::npos) << report;
    EXPECT_NE(report.find("no file matches"), std::string::npos) << report;
  }
  {  // the squares counted instead of the inner corners: the size that is there is named
    const auto result = RunPallet(
        "calibrate --left '" + Path("pairs") + "/left_*.png' --right '" + Path("pairs") +
        "/right_*.png' --board 10x7 --square-mm 25 --out " + (work_ / "rig.yaml").string());
    EXPECT_EQ(result.exit_code, 1) << result.output;
    EXPECT_NE(result.output.find("no 10x7 board in any view, but a 9x6 board was found"),
              std::string::npos)
        << result.output;
  }
  {  // a pictures' folder that cannot be made: found before the work, and no rig written
    std::ofstream(work_ / "a_file") << "x";
    const fs::path rig = work_ / "never.yaml";
    const auto result = RunPallet("calibrate " + PairArgs() + " --out " + rig.string() +
                                  " --pictures " + (work_ / "a_file" / "pictures").string());
    EXPECT_EQ(result.exit_code, 1) << result.output;
    EXPECT_NE(result.output.find("pictures"), std::string::npos) << result.output;
    EXPECT_FALSE(fs::exists(rig));
    const auto no_dir = RunPallet("calibrate " + PairArgs() + " --out " +
                                  (work_ / "no_such_dir" / "rig.yaml").string());
    EXPECT_EQ(no_dir.exit_code, 1) << no_dir.output;
    EXPECT_NE(no_dir.output.find("does not exist"), std::string::npos) << no_dir.output;
  }
  {  // left and right swapped: a data error, exit 1 with the reason, not the usage text
    const auto result = RunPallet("calibrate --left '" + Path("pairs") + "/right_*.png' --right '" +
                                  Path("pairs") + "/left_*.png' --board 9x6 --square-mm 25 --out " +
                                  (work_ / "swapped.yaml").string());
    EXPECT_EQ(result.exit_code, 1) << result.output;
    EXPECT_EQ(result.output.find("usage:"), std::string::npos) << result.output;
  }
  {  // a square size given in metres: warned, naming the unit
    const auto result = RunPallet(
        "calibrate --left '" + Path("pairs") + "/nothing_*.png' --right '" + Path("pairs") +
        "/right_*.png' --board 9x6 --square-mm 0.025 --out " + (work_ / "rig.yaml").string());
    EXPECT_NE(result.output.find("under 5 mm"), std::string::npos) << result.output;
    EXPECT_NE(result.output.find("in metres"), std::string::npos) << result.output;
  }
}

TEST_F(CalibrateCliTest, UsageErrorsExitWithTwo) {
  const std::string out = " --out " + (work_ / "rig.yaml").string();
  for (const std::string& arguments :
       {std::string("calibrate"), "calibrate " + PairArgs(),  // no --out
        "calibrate --left a --right b --square-mm 25" + out,  // no --board
        "calibrate " + PairArgs() + " --sbs x.png" + out,
        "calibrate --left a --right b --board 9by6 --square-mm 25" + out,
        "calibrate --left a --right b --board 9x6 --square-mm -3" + out,
        "calibrate " + PairArgs() + " --model fisheye" + out,
        "calibrate " + PairArgs() + " --bogus 1" + out}) {
    const auto result = RunPallet(arguments);
    EXPECT_EQ(result.exit_code, 2) << arguments << "\n" << result.output;
    EXPECT_NE(result.output.find("usage: pallet calibrate"), std::string::npos) << arguments;
  }
}

}  // namespace
