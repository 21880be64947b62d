// `pallet locate` end to end: the summary, JSON and overlay for a rendered scene, the fork
// adjustment, the sequence mode past corrupt, truncated, wrong-size and black frames, and the
// exit codes and messages for bad input and usage errors.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <chrono>
#include <csignal>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "pallet/core/stereo_rig.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

#include "run_pallet.h"

namespace {

namespace fs = std::filesystem;
const std::string kSource = PALLET_SOURCE_DIR;
using pallet::testing::JsonNumbers;
using pallet::testing::ReadText;
using pallet::testing::RunPallet;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary);
  file << text;
}

std::string JsonString(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": \"");
  if (at == std::string::npos) return "";
  const size_t begin = at + key.size() + 5;
  return json.substr(begin, json.find('"', begin) - begin);
}

// The nominal short side, rendered once per test program run and written as left.png,
// right.png and rig.yaml.
class LocateCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("pallet_locate_cli_test_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    const pallet::Scene scene = pallet::ParseScene(
        "base: " + kSource + "/scenes/short_nominal.yaml\n", "locate_cli_test", kSource);
    frame_ = new pallet::RenderedFrame(pallet::RenderStereoFrame(scene, 5));
    cv::imwrite((*dir_ / "left.png").string(), frame_->left);
    cv::imwrite((*dir_ / "right.png").string(), frame_->right);
    pallet::WriteStereoRig((*dir_ / "rig.yaml").string(), frame_->rig);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete frame_;
  }
  static std::string Path(const std::string& name) { return (*dir_ / name).string(); }
  static std::string PairArgs() {
    return "--rig " + Path("rig.yaml") + " --left " + Path("left.png") + " --right " +
           Path("right.png");
  }
  static fs::path* dir_;
  static pallet::RenderedFrame* frame_;
};
fs::path* LocateCliTest::dir_ = nullptr;
pallet::RenderedFrame* LocateCliTest::frame_ = nullptr;

TEST_F(LocateCliTest, FindsThePalletAndWritesJsonAndOverlay) {
  const auto r = RunPallet("locate " + PairArgs() + " --json " + Path("out.json") + " --overlay " +
                           Path("overlay.png"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("status: found"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("left  pocket"), std::string::npos) << r.output;
  const std::string json = ReadText(Path("out.json"));
  EXPECT_EQ(JsonString(json, "status"), "found");
  const std::vector<double> position = JsonNumbers(json, "position_mm");
  ASSERT_EQ(position.size(), 3u) << json;
  const Eigen::Vector3d truth = frame_->camera_from_pallet.translation() * 1000.0;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(position[i], truth(i), 1.0) << json;
  for (const char* key : {"camera_from_pallet", "yaw_deg", "sigma", "x_mm", "score", "pockets",
                          "center_mm", "width_mm", "height_mm", "timing_ms", "total"}) {
    EXPECT_NE(json.find(std::string("\"") + key + "\""), std::string::npos) << key;
  }
  EXPECT_EQ(json.find("fork_adjustment"), std::string::npos);
  const cv::Mat overlay = cv::imread(Path("overlay.png"));
  EXPECT_EQ(overlay.size(), frame_->left.size());
}

TEST_F(LocateCliTest, ForkAdjustmentInTheTruckFrame) {
  // Truck frame: x forward = camera z, y left = -camera x, z up = -camera y; the camera 50 mm
  // above and 300 mm behind the fork reference point.
  WriteText(Path("truck.yaml"),
            "%YAML:1.0\ntruck_from_camera: !!opencv-matrix\n  rows: 4\n  cols: 4\n  dt: d\n"
            "  data: [0, 0, 1, -0.3,  -1, 0, 0, 0,  0, -1, 0, 0.05,  0, 0, 0, 1]\n");
  const auto r = RunPallet("locate " + PairArgs() + " --truck-from-camera " + Path("truck.yaml") +
                           " --json " + Path("fork.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = ReadText(Path("fork.json"));
  ASSERT_NE(json.find("fork_adjustment"), std::string::npos) << json;
  // The pockets' entry: on the face at 950 mm, 22 mm below the face centre (the pockets' centre
  // height on the short side).
  const double pocket_y = frame_->pockets[0].center_in_camera.y();
  const size_t at = json.find("\"travel_mm\": ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_NEAR(std::stod(json.substr(at + 13)), 950.0 - 300.0, 1.5);
  const size_t lift = json.find("\"lift_mm\": ");
  EXPECT_NEAR(std::stod(json.substr(lift + 11)), 50.0 - pocket_y * 1000.0, 1.5);

  WriteText(Path("bad_truck.yaml"), "%YAML:1.0\nsomething_else: 1\n");
  const auto bad =
      RunPallet("locate " + PairArgs() + " --truck-from-camera " + Path("bad_truck.yaml"));
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("truck_from_camera"), std::string::npos) << bad.output;
}

TEST_F(LocateCliTest, SequenceKeepsGoingPastBadFrames) {
  const fs::path seq = *dir_ / "sequence";
  fs::create_directories(seq);
  fs::copy_file(Path("left.png"), seq / "0001_left.png");
  fs::copy_file(Path("right.png"), seq / "0001_right.png");
  // Corrupt: random bytes named as a PNG.
  WriteText(seq / "0002_left.png", std::string(5000, '\x5a'));
  fs::copy_file(Path("right.png"), seq / "0002_right.png");
  // Truncated: the first half of a PNG.
  const std::string png = ReadText(Path("left.png"));
  WriteText(seq / "0003_left.png", png.substr(0, png.size() / 2));
  fs::copy_file(Path("right.png"), seq / "0003_right.png");
  // Wrong size.
  cv::Mat small(360, 640, CV_8U, cv::Scalar(90));
  cv::imwrite((seq / "0004_left.png").string(), small);
  cv::imwrite((seq / "0004_right.png").string(), small);
  // Black.
  const cv::Mat black = cv::Mat::zeros(frame_->left.size(), frame_->left.type());
  cv::imwrite((seq / "0005_left.png").string(), black);
  cv::imwrite((seq / "0005_right.png").string(), black);
  // Missing right view.
  fs::copy_file(Path("left.png"), seq / "0006_left.png");
  // Good again.
  fs::copy_file(Path("left.png"), seq / "0007_left.png");
  fs::copy_file(Path("right.png"), seq / "0007_right.png");
  // A right view without its left one; a pair named in upper case.
  fs::copy_file(Path("right.png"), seq / "0008_RIGHT.png");
  fs::copy_file(Path("left.png"), seq / "0009_LEFT.png");
  fs::copy_file(Path("right.png"), seq / "0009_Right.png");

  const auto r = RunPallet("locate --rig " + Path("rig.yaml") + " --sequence " + seq.string() +
                           " --json " + Path("seq.jsonl"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<std::string> lines;
  std::stringstream text(ReadText(Path("seq.jsonl")));
  for (std::string line; std::getline(text, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 9u) << r.output;
  const std::vector<std::string> expected = {"found",     "bad_input", "bad_input",
                                             "bad_input", "bad_input", "bad_input",
                                             "found",     "bad_input", "found"};
  for (size_t i = 0; i < lines.size(); ++i) {
    EXPECT_EQ(JsonString(lines[i], "status"), expected[i]) << lines[i];
    EXPECT_NE(lines[i].find("\"frame\": " + std::to_string(i)), std::string::npos) << lines[i];
    if (expected[i] == "bad_input") {
      EXPECT_FALSE(JsonString(lines[i], "message").empty()) << lines[i];
      EXPECT_NE(lines[i].find("\"pallets\": []"), std::string::npos) << lines[i];
    }
  }
  // The temporal filter: every found frame (the same one) fused, bad frames leave it standing.
  EXPECT_NE(lines[0].find("\"filtered\": {\"valid\": true"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("\"frames_used\": 1,"), std::string::npos) << lines[0];
  EXPECT_NE(lines[5].find("\"frames_used\": 1,"), std::string::npos) << lines[5];
  EXPECT_NE(lines[8].find("\"frames_used\": 3,"), std::string::npos) << lines[8];
  EXPECT_NE(lines[3].find("calibrated for"), std::string::npos) << lines[3];
  EXPECT_NE(lines[4].find("black"), std::string::npos) << lines[4];
  EXPECT_NE(lines[5].find("no right image for 0006_left.png"), std::string::npos) << lines[5];
  EXPECT_NE(lines[7].find("no left image for 0008_RIGHT.png"), std::string::npos) << lines[7];
}

TEST_F(LocateCliTest, TruncatedVideoEndsWithALineAndFails) {
  cv::Mat sbs;
  cv::hconcat(frame_->left, frame_->right, sbs);
  cv::Mat colour;
  cv::cvtColor(sbs, colour, cv::COLOR_GRAY2BGR);
  cv::VideoWriter writer(Path("long.avi"), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30,
                         colour.size());
  if (!writer.isOpened()) GTEST_SKIP() << "this OpenCV cannot write MJPG video";
  for (int i = 0; i < 6; ++i) writer.write(colour);
  writer.release();
  const std::string bytes = ReadText(Path("long.avi"));
  WriteText(Path("cut.avi"), bytes.substr(0, bytes.size() / 2));
  cv::VideoCapture probe(Path("cut.avi"));
  if (!probe.isOpened() || probe.get(cv::CAP_PROP_FRAME_COUNT) < 6) {
    GTEST_SKIP() << "this OpenCV does not open a truncated AVI with its frame count";
  }
  const auto r = RunPallet("locate --rig " + Path("rig.yaml") + " --sequence " + Path("cut.avi"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("the video ended early"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("of 6 frames"), std::string::npos) << r.output;
}

TEST_F(LocateCliTest, EveryRunWritesItsJsonAndUnwritableOutputFailsFirst) {
  // A result from an earlier run never stays at the path.
  WriteText(Path("stale.json"), "{\"status\": \"found\"}\n");
  auto r = RunPallet("locate --rig " + Path("rig.yaml") + " --left " + Path("left.png") +
                     " --right " + Path("nothing.png") + " --json " + Path("stale.json"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  const std::string json = ReadText(Path("stale.json"));
  EXPECT_EQ(JsonString(json, "status"), "bad_input") << json;
  EXPECT_NE(JsonString(json, "message").find("nothing.png"), std::string::npos) << json;
  // A garbage rig too.
  WriteText(Path("garbage_rig.yaml"), "%YAML:1.0\nM1: 7\n");
  r = RunPallet("locate --rig " + Path("garbage_rig.yaml") + " --left " + Path("left.png") +
                " --right " + Path("right.png") + " --json " + Path("stale.json"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(JsonString(ReadText(Path("stale.json")), "status"), "bad_input");
  // An output folder that does not exist is found before the work.
  r = RunPallet("locate " + PairArgs() + " --json " + Path("no_such_dir/out.json"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("status: found"), std::string::npos) << r.output;
}

TEST_F(LocateCliTest, SwappedViewsAreBadInputNotAnEmptySlot) {
  const auto r = RunPallet("locate --rig " + Path("rig.yaml") + " --left " + Path("right.png") +
                           " --right " + Path("left.png") + " --json " + Path("swapped.json"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("swapped"), std::string::npos) << r.output;
  const std::string json = ReadText(Path("swapped.json"));
  EXPECT_EQ(JsonString(json, "status"), "bad_input") << json;
  EXPECT_NE(json.find("\"window_check\""), std::string::npos) << json;
}

TEST_F(LocateCliTest, SideBySideSequenceFromAVideoFile) {
  // Not every OpenCV build writes video: the test needs MJPG in AVI.
  cv::Mat sbs;
  cv::hconcat(frame_->left, frame_->right, sbs);
  cv::Mat colour;
  cv::cvtColor(sbs, colour, cv::COLOR_GRAY2BGR);
  cv::VideoWriter writer(Path("video.avi"), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30,
                         colour.size());
  if (!writer.isOpened()) GTEST_SKIP() << "this OpenCV cannot write MJPG video";
  writer.write(colour);
  writer.write(colour);
  writer.release();
  const auto r = RunPallet("locate --rig " + Path("rig.yaml") + " --sequence " + Path("video.avi"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"frame\": 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\"status\": \"found\""), std::string::npos) << r.output;
}

TEST_F(LocateCliTest, BadInputAndUsageErrors) {
  auto r = RunPallet("locate --rig " + Path("rig.yaml") + " --left " + Path("missing.png") +
                     " --right " + Path("right.png"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("missing.png: no such file"), std::string::npos) << r.output;

  cv::Mat small(360, 640, CV_8U, cv::Scalar(90));
  cv::imwrite(Path("small.png"), small);
  r = RunPallet("locate --rig " + Path("rig.yaml") + " --left " + Path("left.png") + " --right " +
                Path("small.png"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("same size"), std::string::npos) << r.output;

  const cv::Mat black = cv::Mat::zeros(frame_->left.size(), frame_->left.type());
  cv::imwrite(Path("black.png"), black);
  r = RunPallet("locate --rig " + Path("rig.yaml") + " --left " + Path("black.png") + " --right " +
                Path("black.png"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("black"), std::string::npos) << r.output;

  r = RunPallet("locate " + PairArgs() + " --expect-mm 0,nan,950");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunPallet("locate --rig " + Path("rig.yaml"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunPallet("locate " + PairArgs() + " --side sideways");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunPallet("locate --rig " + Path("rig.yaml") + " --sequence " + Path("nowhere"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no such folder"), std::string::npos) << r.output;
}

// `pallet config --defaults` is a configuration file `--show` and `locate --config` read back; a
// file's option takes effect and the JSON records it; a bad key fails before any work.
TEST_F(LocateCliTest, ConfigFileSetsOptionsByName) {
  auto r = RunPallet("config --defaults");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("max_sigma_mm: "), std::string::npos) << r.output;
  WriteText(Path("defaults.yaml"), r.output);
  r = RunPallet("config --show " + Path("defaults.yaml"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("changes 0 options"), std::string::npos) << r.output;

  // A found frame needs 1-sigma errors under 1 micrometre: low_confidence.
  WriteText(Path("strict.yaml"), "localizer:\n  max_sigma_mm: 0.001\n");
  r = RunPallet("locate " + PairArgs() + " --config " + Path("strict.yaml") + " --json " +
                Path("strict.json"));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  const std::string json = ReadText(Path("strict.json"));
  EXPECT_EQ(JsonString(json, "status"), "low_confidence") << json;
  EXPECT_NE(json.find("\"localizer.max_sigma_mm\": 0.001"), std::string::npos) << json;
  EXPECT_NE(json.find("strict.yaml"), std::string::npos) << json;

  // Without a file the JSON says so.
  r = RunPallet("locate " + PairArgs() + " --json " + Path("plain.json"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(ReadText(Path("plain.json")).find("\"config\": {\"file\": null, \"changed\": {}}"),
            std::string::npos);

  WriteText(Path("typo.yaml"), "localizer:\n  max_sigma: 2\n");
  r = RunPallet("locate " + PairArgs() + " --config " + Path("typo.yaml"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("typo.yaml:2:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("max_sigma_mm"), std::string::npos) << r.output;
  r = RunPallet("config --show " + Path("typo.yaml"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  r = RunPallet("config");
  EXPECT_EQ(r.exit_code, 2) << r.output;
}

// A recording as the camera gives it (raw, distorted, colour, side by side, with its SN.conf):
// `pallet render --video`, then `pallet locate --video` through the capture thread, against the
// recording's truth; each line has its capture record and the last line the summary.
TEST_F(LocateCliTest, RawColourVideoThroughTheCameraPath) {
  const std::string dir = Path("recording");
  auto r = RunPallet("render " + kSource + "/scenes/short_raw_distorted.yaml --video " + dir +
                     " --frames 3 --seed 4");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(dir + "/SN10001234.conf")) << r.output;
  r = RunPallet("rig import-zed " + dir + "/SN10001234.conf --width 1280 --height 720 --out " +
                dir + "/zed.yaml");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  cv::VideoCapture probe(dir + "/video.avi");
  cv::Mat first;
  ASSERT_TRUE(probe.read(first));
  EXPECT_EQ(first.size(), cv::Size(2560, 720));
  EXPECT_EQ(first.channels(), 3);

  std::vector<std::string> truth;
  {
    std::istringstream lines(ReadText(dir + "/truth.jsonl"));
    for (std::string line; std::getline(lines, line);) truth.push_back(line);
  }
  ASSERT_EQ(truth.size(), 3u);
  for (const char* mode : {"", " --realtime"}) {
    r = RunPallet("locate --rig " + dir + "/zed.yaml --video " + dir + "/video.avi" + mode +
                  " --json " + Path("video.jsonl"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    std::istringstream lines(ReadText(Path("video.jsonl")));
    std::vector<std::string> out;
    for (std::string line; std::getline(lines, line);) out.push_back(line);
    ASSERT_EQ(out.size(), 4u) << mode;
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(JsonString(out[i], "status"), "found") << out[i];
      const std::vector<double> position = JsonNumbers(out[i], "position_mm");
      const std::vector<double> expected = JsonNumbers(truth[i], "position_mm");
      ASSERT_EQ(position.size(), 3u) << out[i];
      ASSERT_EQ(expected.size(), 3u) << truth[i];
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(position[k], expected[k], 1.0) << mode << out[i];
      EXPECT_NE(out[i].find("\"capture\": {\"index\": " + std::to_string(i)), std::string::npos)
          << out[i];
      EXPECT_NE(out[i].find("\"latency_ms\": "), std::string::npos);
    }
    EXPECT_NE(out[3].find("\"summary\": {"), std::string::npos) << out[3];
    EXPECT_NE(out[3].find("\"frames_read\": 3"), std::string::npos) << out[3];
    EXPECT_NE(out[3].find("\"end\": \"end of input\""), std::string::npos) << out[3];
    if (std::string(mode).empty()) {
      EXPECT_NE(out[3].find("\"dropped\": 0"), std::string::npos) << out[3];
    }
  }
}

// Ctrl-C (SIGINT) stops a live run cleanly: exit 0, the lines so far, and the summary saying so.
TEST_F(LocateCliTest, InterruptEndsALiveRunWithItsSummary) {
  const std::string dir = Path("slow_recording");
  auto r = RunPallet("render " + kSource + "/scenes/short_raw_distorted.yaml --video " + dir +
                     " --frames 40 --fps 5 --codec mjpg --seed 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunPallet("rig import-zed " + dir + "/SN10001234.conf --width 1280 --height 720 --out " +
                dir + "/zed.yaml");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string program = std::string(PALLET_BINARY_DIR) + "/bin/pallet";
  const std::string rig = dir + "/zed.yaml", video = dir + "/video.avi", json = Path("int.jsonl");
  const pid_t pid = fork();
  if (pid == 0) {
    freopen("/dev/null", "w", stderr);
    execl(program.c_str(), program.c_str(), "locate", "--rig", rig.c_str(), "--video",
          video.c_str(), "--realtime", "--json", json.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(pid, 0);
  usleep(3000 * 1000);  // 40 frames at 5 Hz take 8 s
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::istringstream lines(ReadText(json));
  std::vector<std::string> out;
  for (std::string line; std::getline(lines, line);) out.push_back(line);
  ASSERT_GE(out.size(), 2u);
  EXPECT_LT(out.size(), 40u);
  EXPECT_NE(out.back().find("\"summary\": {"), std::string::npos) << out.back();
  EXPECT_NE(out.back().find("\"end\": \"interrupted\""), std::string::npos) << out.back();
}

// A stream that stops mid-way (a camera unplugged: the source stays open and gives nothing): the
// frames so far, then 2 s later a bad_input line and the summary saying why, exit 1, no hang.
// The stream is a recording written into a FIFO whose writer stops writing and keeps it open.
TEST_F(LocateCliTest, StreamThatStopsEndsWithALineAndFails) {
  const std::string dir = Path("stalled_recording");
  auto r = RunPallet("render " + kSource + "/scenes/short_raw_distorted.yaml --video " + dir +
                     " --frames 3 --codec yuv --seed 5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunPallet("rig import-zed " + dir + "/SN10001234.conf --width 1280 --height 720 --out " +
                dir + "/zed.yaml");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string bytes = ReadText(dir + "/video.avi");
  ASSERT_GT(bytes.size(), 1000u);
  const std::string fifo = Path("stalled.avi");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::atomic<bool> done{false};
  // The header and about two of the three frames, then nothing until the program has ended.
  std::thread writer([&] {
    const int fd = open(fifo.c_str(), O_WRONLY);
    if (fd < 0) return;
    const size_t part = bytes.size() * 4 / 5;
    for (size_t at = 0; at < part;) {
      const ssize_t n = write(fd, bytes.data() + at, part - at);
      if (n <= 0) break;
      at += static_cast<size_t>(n);
    }
    while (!done) usleep(20 * 1000);
    close(fd);
  });
  const auto start = std::chrono::steady_clock::now();
  r = RunPallet("locate --rig " + dir + "/zed.yaml --video " + fifo + " --json " +
                Path("stalled.jsonl"));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  done = true;
  writer.join();
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_LT(seconds, 20.0);
  EXPECT_NE(r.output.find("no frame for 2.0 s"), std::string::npos) << r.output;
  std::istringstream lines(ReadText(Path("stalled.jsonl")));
  std::vector<std::string> out;
  for (std::string line; std::getline(lines, line);) out.push_back(line);
  ASSERT_GE(out.size(), 3u);
  EXPECT_EQ(JsonString(out[0], "status"), "found") << out[0];
  EXPECT_EQ(JsonString(out[out.size() - 2], "status"), "bad_input");
  EXPECT_NE(out.back().find("stopped giving frames"), std::string::npos) << out.back();
}

TEST_F(LocateCliTest, CameraThatIsNotThereAndLiveUsageErrors) {
  auto r = RunPallet("locate --rig " + Path("rig.yaml") + " --camera /dev/video_not_here");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("/dev/video_not_here: no camera"), std::string::npos) << r.output;
  r = RunPallet("locate --rig " + Path("rig.yaml") + " --camera 0 --camera-mode hd4k");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunPallet("locate " + PairArgs() + " --realtime");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunPallet("locate " + PairArgs() + " --fps 30");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunPallet("locate --rig " + Path("rig.yaml") + " --video " + Path("rig.yaml"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("cannot be opened as a video"), std::string::npos) << r.output;
}

TEST_F(LocateCliTest, NegativeSceneExitsWithNotFound) {
  const pallet::Scene scene = pallet::ParseScene(
      "base: " + kSource + "/scenes/short_empty_slot.yaml\n", "locate_cli_test", kSource);
  const pallet::RenderedFrame empty = pallet::RenderStereoFrame(scene, 2);
  cv::imwrite(Path("empty_left.png"), empty.left);
  cv::imwrite(Path("empty_right.png"), empty.right);
  const auto r =
      RunPallet("locate --rig " + Path("rig.yaml") + " --left " + Path("empty_left.png") +
                " --right " + Path("empty_right.png") + " --json " + Path("empty.json"));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_EQ(JsonString(ReadText(Path("empty.json")), "status"), "no_pallet");
}

}  // namespace
