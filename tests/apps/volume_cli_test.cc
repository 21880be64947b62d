// `pallet check-volume` end to end: a rendered slot with a box on the beams is occupied (exit 3)
// with the box in the JSON and the overlay written; a volume before a textured wall is free
// (exit 0); a flat back is cannot_tell (exit 4); bad input exits 1, usage errors 2.
#include <algorithm>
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

class VolumeCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pallet_volume_cli_test_" + std::to_string(getpid()) + "_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Renders the empty slot with `extra` scene lines into dir_/scene.
  void Write(const std::string& extra) {
    const pallet::Scene scene = pallet::ParseScene(
        "base: " + kSource + "/scenes/short_empty_slot.yaml\n" + extra, "volume_cli_test", kSource);
    pallet::WriteRenderedFrame(pallet::RenderStereoFrame(scene, 7), (dir_ / "scene").string());
  }
  std::string PairArgs() const {
    const fs::path s = dir_ / "scene";
    return "--rig " + (s / "rig.yaml").string() + " --left " + (s / "left.png").string() +
           " --right " + (s / "right.png").string();
  }

  fs::path dir_;
};

TEST_F(VolumeCliTest, BoxOnTheBeamsIsOccupiedWithItsPlace) {
  Write(
      "boxes: [{name: box, frame: rack, position_mm: [250, -128, 500], size_mm: [250, 400, "
      "300], material: cardboard}]\n");
  const std::string json = (dir_ / "volume.json").string();
  const std::string overlay = (dir_ / "volume.png").string();
  const auto r = RunPallet("check-volume " + PairArgs() +
                           " --volume-mm 880,400,1200 --above-beam --expect-mm 0,72,1000 --json " +
                           json + " --overlay " + overlay);
  ASSERT_EQ(r.exit_code, 3) << r.output;
  EXPECT_EQ(r.output.rfind("occupied: ", 0), 0u) << r.output;
  const std::string text = ReadText(json);
  EXPECT_TRUE(IsOneJsonObject(text)) << text;
  EXPECT_NE(text.find("\"status\": \"occupied\""), std::string::npos) << text;
  const std::vector<double> centre = JsonNumbers(text, "center_mm");
  ASSERT_EQ(centre.size(), 3u) << text;
  EXPECT_NEAR(centre[0], 250.0, 40.0);  // the box's centre across the slot
  EXPECT_GT(fs::file_size(overlay), 1000u);
}

TEST_F(VolumeCliTest, VolumeBeforeATexturedWallIsFreeAndAFlatOneCannotTell) {
  Write("");
  auto r =
      RunPallet("check-volume " + PairArgs() + " --volume-mm 500,250,600 --center-mm 0,-150,1500");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.rfind("free: ", 0), 0u) << r.output;
  Write("rack: {wall_material: {type: textureless, albedo: 0.5}}\n");
  r = RunPallet("check-volume " + PairArgs() + " --volume-mm 500,250,600 --center-mm 0,-150,1500");
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_EQ(r.output.rfind("cannot_tell: ", 0), 0u) << r.output;
}

// A configuration file sets the check's options (`pallet config --defaults --rack`): asking for
// every pixel of the volume measured makes the free slot cannot_tell; the JSON records the file
// and what it changed; a key that is not an option is bad input naming its line.
TEST_F(VolumeCliTest, AConfigFileSetsTheChecksOptionsAndTheJsonRecordsIt) {
  Write("");
  const std::string args = PairArgs() + " --volume-mm 500,250,600 --center-mm 0,-150,1500";
  const std::string strict = (dir_ / "strict.yaml").string();
  std::ofstream(strict) << "volume:\n  min_measured_share: 1.0\n";
  const std::string json = (dir_ / "strict.json").string();
  auto r = RunPallet("check-volume " + args + " --config " + strict + " --json " + json);
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_EQ(r.output.rfind("cannot_tell: ", 0), 0u) << r.output;
  const std::string text = ReadText(json);
  EXPECT_TRUE(IsOneJsonObject(text)) << text;
  EXPECT_NE(text.find("\"config\": {\"file\": \"" + strict +
                      "\", \"changed\": {\"volume.min_measured_share\": 1}}"),
            std::string::npos)
      << text;
  const std::string typo = (dir_ / "typo.yaml").string();
  std::ofstream(typo) << "volume:\n  min_measured_shares: 1.0\n";
  r = RunPallet("check-volume " + args + " --config " + typo);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("typo.yaml:2:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not an option"), std::string::npos) << r.output;
}

TEST_F(VolumeCliTest, ASequenceGivesOneLinePerFrame) {
  // The empty slot, then the same slot with a box in the volume of air before the wall.
  const fs::path frames = dir_ / "frames";
  fs::create_directories(frames);
  Write("");
  fs::copy_file(dir_ / "scene" / "left.png", frames / "000_left.png");
  fs::copy_file(dir_ / "scene" / "right.png", frames / "000_right.png");
  fs::copy_file(dir_ / "scene" / "rig.yaml", dir_ / "rig.yaml");
  Write(
      "boxes: [{name: box, frame: camera, position_mm: [0, -150, 1500], size_mm: [200, 200, 200], "
      "material: cardboard}]\n");
  fs::copy_file(dir_ / "scene" / "left.png", frames / "001_left.png");
  fs::copy_file(dir_ / "scene" / "right.png", frames / "001_right.png");
  const std::string json = (dir_ / "lines.jsonl").string();
  const auto r = RunPallet("check-volume --rig " + (dir_ / "rig.yaml").string() + " --sequence " +
                           frames.string() + " --volume-mm 500,250,600 --center-mm 0,-150,1500" +
                           " --json " + json);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("pallet check-volume: 2 frames: free 1 occupied 1"), std::string::npos)
      << r.output;
  const std::string text = ReadText(json);
  EXPECT_TRUE(IsJsonLines(text)) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2) << text;
  EXPECT_NE(text.find("\"frame\": 0, \"source\": \"000_left.png\", \"status\": \"free\""),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\"frame\": 1, \"source\": \"001_left.png\", \"status\": \"occupied\""),
            std::string::npos)
      << text;
}

TEST_F(VolumeCliTest, BadInputExitsWithOneAndUsageWithTwo) {
  Write("");
  auto r =
      RunPallet("check-volume " + PairArgs() + " --volume-mm 500,250,600 --center-mm 0,0,-900");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad input"), std::string::npos) << r.output;
  r = RunPallet("check-volume --rig " + (dir_ / "missing.yaml").string() + " --sbs x.png " +
                "--volume-mm 1,1,1 --above-beam");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  const std::string sbs = "check-volume --rig r.yaml --sbs f.png ";
  EXPECT_EQ(RunPallet("check-volume").exit_code, 2);
  EXPECT_EQ(RunPallet(sbs + "--volume-mm 1,1,1").exit_code, 2);  // neither placement
  EXPECT_EQ(RunPallet(sbs + "--volume-mm 1,1,1 --above-beam --center-mm 0,0,1").exit_code, 2);
  EXPECT_EQ(RunPallet(sbs + "--volume-mm 1,1 --above-beam").exit_code, 2);
  EXPECT_EQ(RunPallet(sbs + "--volume-mm 1,0,1 --above-beam").exit_code, 2);
  EXPECT_EQ(RunPallet(sbs + "--volume-mm 1,1,1 --center-mm 0,0,1 --expect-mm 0,72,1000").exit_code,
            2);
  EXPECT_EQ(RunPallet("check-volume --help").exit_code, 0);
}

}  // namespace
