// `pallet rack` end to end: a rendered empty slot's beam found against its truth, with the JSON
// and the overlay written; exit codes for a beam that cannot be measured, bad input and usage.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

#include "run_pallet.h"

namespace {

namespace fs = std::filesystem;
const std::string kSource = PALLET_SOURCE_DIR;

using pallet::testing::IsJsonLines;
using pallet::testing::IsOneJsonObject;
using pallet::testing::JsonNumbers;
using pallet::testing::ReadText;
using pallet::testing::RunPallet;

class RackCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pallet_rack_cli_test_" + std::to_string(getpid()) + "_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Renders an empty slot with the beam's paint given, into dir_/scene.
  pallet::RenderedFrame Write(const std::string& beam_material) {
    const pallet::Scene scene =
        pallet::ParseScene("base: " + kSource +
                               "/scenes/short_nominal.yaml\n"
                               "pallet: {present: false}\n"
                               "rack: {position_mm: [-8, 6, 955], yaw_deg: -0.8, beam_material: " +
                               beam_material + "}\n",
                           "rack_cli_test", kSource);
    const pallet::RenderedFrame frame = pallet::RenderStereoFrame(scene, 5);
    pallet::WriteRenderedFrame(frame, (dir_ / "scene").string());
    return frame;
  }
  std::string PairArgs() const {
    const fs::path s = dir_ / "scene";
    return "--rig " + (s / "rig.yaml").string() + " --left " + (s / "left.png").string() +
           " --right " + (s / "right.png").string();
  }

  fs::path dir_;
};

TEST_F(RackCliTest, FindsTheBeamOfARenderedEmptySlot) {
  const pallet::RenderedFrame frame =
      Write("{type: rack_paint, albedo: 0.35, texture_contrast: 0.1, feature_size_mm: 3}");
  const std::string json = (dir_ / "beam.json").string();
  const std::string overlay = (dir_ / "beam.png").string();
  const auto r = RunPallet("rack " + PairArgs() + " --json " + json + " --overlay " + overlay);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("found"), std::string::npos) << r.output;
  const std::string text = ReadText(json);
  EXPECT_TRUE(IsOneJsonObject(text)) << text;
  EXPECT_NE(text.find("\"status\": \"found\""), std::string::npos) << text;
  const std::vector<double> edge_mm = JsonNumbers(text, "edge_mm");
  ASSERT_EQ(edge_mm.size(), 3u) << text;
  // The uprights were looked for (out of view in this wide bay: not found, with why).
  EXPECT_NE(text.find("\"uprights\": [{\"side\": \"left\", \"found\": false, \"message\""),
            std::string::npos)
      << text;
  // The truth at the reported edge's x.
  const Eigen::Vector3d axis = frame.camera_from_beam.linear().col(0);
  const Eigen::Vector3d origin = frame.camera_from_beam.translation();
  const Eigen::Vector3d truth = origin + axis * ((edge_mm[0] / 1000.0 - origin.x()) / axis.x());
  EXPECT_NEAR(edge_mm[1], truth.y() * 1000.0, 1.5);
  EXPECT_NEAR(edge_mm[2], truth.z() * 1000.0, 2.0);
  EXPECT_TRUE(fs::exists(overlay));
  EXPECT_GT(fs::file_size(overlay), 1000u);
}

TEST_F(RackCliTest, BeamWithoutTextureExitsWithThreeAndSaysItCannotTell) {
  Write("{type: rack_paint, albedo: 0.35, texture_contrast: 0.0}");
  const auto r = RunPallet("rack " + PairArgs());
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("low_confidence: cannot tell"), std::string::npos) << r.output;
}

// A configuration file sets the beam's options (volume.beam, as `pallet config --defaults
// --rack` lists them): a 1-sigma limit of 0.01 mm makes the beam found above too uncertain to
// act on; the JSON records the file and what it changed; `config --show --rack` reads the
// defaults back unchanged.
TEST_F(RackCliTest, AConfigFileSetsTheBeamsOptionsAndTheJsonRecordsIt) {
  Write("{type: rack_paint, albedo: 0.35, texture_contrast: 0.1, feature_size_mm: 3}");
  const std::string strict = (dir_ / "strict.yaml").string();
  std::ofstream(strict) << "volume:\n  beam: {max_height_sigma_mm: 0.01}\n";
  const std::string json = (dir_ / "strict.json").string();
  auto r = RunPallet("rack " + PairArgs() + " --config " + strict + " --json " + json);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("too uncertain"), std::string::npos) << r.output;
  const std::string text = ReadText(json);
  EXPECT_TRUE(IsOneJsonObject(text)) << text;
  EXPECT_NE(text.find("\"config\": {\"file\": \"" + strict +
                      "\", \"changed\": {\"volume.beam.max_height_sigma_mm\": 0.01}}"),
            std::string::npos)
      << text;
  r = RunPallet("rack " + PairArgs() + " --json " + json);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(ReadText(json).find("\"config\": {\"file\": null, \"changed\": {}}"),
            std::string::npos);

  r = RunPallet("config --defaults --rack");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("hidden_min_zncc: 0.2"), std::string::npos);
  const std::string defaults = (dir_ / "defaults.yaml").string();
  std::ofstream(defaults) << r.output;
  r = RunPallet("config --show " + defaults + " --rack");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("changes 0 options"), std::string::npos) << r.output.substr(0, 200);
  r = RunPallet("rack " + PairArgs() + " --config " + (dir_ / "missing.yaml").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
}

TEST_F(RackCliTest, BadInputExitsWithOne) {
  Write("rack_paint");
  const fs::path s = dir_ / "scene";
  auto r = RunPallet("rack --rig " + (s / "rig.yaml").string() + " --left " +
                     (s / "left.png").string() + " --right " + (dir_ / "missing.png").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("missing.png"), std::string::npos) << r.output;
  r = RunPallet("rack " + PairArgs() + " --expect-mm 0,72,-500");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad input"), std::string::npos) << r.output;
  r = RunPallet("rack " + PairArgs() + " --expect-mm 4000,72,1000");
  EXPECT_EQ(r.exit_code, 1) << r.output;
}

TEST_F(RackCliTest, ASequenceGivesOneLinePerFrameAndGoesOnPastABadOne) {
  Write("{type: rack_paint, albedo: 0.35, texture_contrast: 0.1, feature_size_mm: 3}");
  const fs::path s = dir_ / "scene", frames = dir_ / "frames";
  fs::create_directories(frames);
  fs::copy_file(s / "left.png", frames / "000_left.png");
  fs::copy_file(s / "right.png", frames / "000_right.png");
  fs::copy_file(s / "left.png", frames / "001_left.png");  // without its right image
  const std::string json = (dir_ / "lines.jsonl").string();
  const auto r = RunPallet("rack --rig " + (s / "rig.yaml").string() + " --sequence " +
                           frames.string() + " --json " + json);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("pallet rack: 2 frames: bad_input 1 found 1"), std::string::npos)
      << r.output;
  const std::string text = ReadText(json);
  EXPECT_TRUE(IsJsonLines(text)) << text;
  ASSERT_EQ(std::count(text.begin(), text.end(), '\n'), 2) << text;
  EXPECT_EQ(text.rfind("{\"frame\": 0, \"source\": \"000_left.png\", \"status\": \"found\"", 0), 0u)
      << text;
  EXPECT_NE(text.find("\"frame\": 1, \"source\": \"001_left.png\", \"status\": \"bad_input\""),
            std::string::npos)
      << text;
  EXPECT_EQ(RunPallet("rack --rig r.yaml --sequence " + frames.string() + " --sbs f.png").exit_code,
            2);
  EXPECT_EQ(
      RunPallet("rack --rig r.yaml --sequence " + frames.string() + " --overlay o.png").exit_code,
      2);
  EXPECT_EQ(RunPallet("rack --rig " + (s / "rig.yaml").string() + " --sequence " +
                      (dir_ / "nowhere").string())
                .exit_code,
            1);
}

TEST_F(RackCliTest, UsageErrorsExitWithTwo) {
  EXPECT_EQ(RunPallet("rack").exit_code, 2);
  EXPECT_EQ(RunPallet("rack --rig r.yaml --left l.png").exit_code, 2);
  EXPECT_EQ(RunPallet("rack --rig r.yaml --sbs f.png --left l.png --right r.png").exit_code, 2);
  EXPECT_EQ(RunPallet("rack --rig r.yaml --sbs f.png --expect-mm 1,2").exit_code, 2);
  EXPECT_EQ(RunPallet("rack --rig r.yaml --sbs f.png --bogus 1").exit_code, 2);
  EXPECT_EQ(RunPallet("rack --help").exit_code, 0);
}

}  // namespace
