// `pallet eval`: the smoke suite passes its requirements (this is CI's regression check of the
// whole pipeline against ground truth), bad suites and usage get their exit codes.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "run_pallet.h"

namespace pallet {
namespace {

namespace fs = std::filesystem;
using pallet::testing::ReadText;
using pallet::testing::RunPallet;

const std::string kSuites = std::string(PALLET_SOURCE_DIR) + "/scenes/suites";

fs::path TempDir(const std::string& name) {
  return fs::path(::testing::TempDir()) / (name + "_" + std::to_string(getpid()));
}

// The smoke suite's limits hold for the product and fail without either refinement: the
// ablations alone (on the same frames, kept in a folder) do not meet them.
TEST(EvalCli, TheSmokeSuiteMeetsItsRequirementsAndABrokenStageDoesNot) {
  const fs::path out = TempDir("eval_smoke");
  const std::string frames = " --frames-dir " + (out / "frames").string();
  auto run = RunPallet("eval " + kSuites + "/smoke.yaml --out " + (out / "full").string() + frames +
                       " --jobs 2");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(run.output.find("requirement not met"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("smoke: 27/27 frames"), std::string::npos) << run.output;
  const std::string md = ReadText((out / "full" / "summary.md").string());
  EXPECT_NE(md.find("Requirements: all met."), std::string::npos) << md;
  EXPECT_NE(md.find("Frames not as expected (full variant): 0"), std::string::npos) << md;
  const std::string csv = ReadText((out / "full" / "frames.csv").string());
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 27);
  EXPECT_TRUE(fs::exists(out / "full" / "plots" / "placement_smoke_short_placement.png"));

  run = RunPallet("eval " + kSuites + "/smoke.yaml --out " + (out / "coarse").string() + frames +
                  " --variants coarse_only");
  EXPECT_EQ(run.exit_code, 3) << run.output;
  EXPECT_NE(run.output.find("short_faces (coarse_only): 8 frames, 0 as expected"),
            std::string::npos)
      << run.output;
  run = RunPallet("eval " + kSuites + "/smoke.yaml --out " + (out / "no_subpixel").string() +
                  frames + " --variants no_subpixel");
  EXPECT_EQ(run.exit_code, 3) << run.output;
  EXPECT_NE(run.output.find("requirement not met: z RMS error"), std::string::npos) << run.output;
  // The ablations read the frames the first run kept.
  const std::string lines = ReadText((out / "no_subpixel" / "frames.jsonl").string());
  EXPECT_NE(lines.find("\"frame_read\": true"), std::string::npos);
  EXPECT_EQ(lines.find("\"frame_read\": false"), std::string::npos);
  fs::remove_all(out);
}

TEST(EvalCli, AnImpossibleRequirementExitsThree) {
  const fs::path dir = TempDir("eval_strict");
  fs::create_directories(dir);
  std::ofstream(dir / "strict.yaml")
      << "groups:\n  - {name: strict, kind: detection, scene: " << PALLET_SOURCE_DIR
      << "/scenes/short_nominal.yaml,\n     require: {max_rms_mm: 0.000001}}\n";
  const auto run =
      RunPallet("eval " + (dir / "strict.yaml").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(run.exit_code, 3) << run.output;
  EXPECT_NE(run.output.find("requirement not met: x RMS error"), std::string::npos) << run.output;
  fs::remove_all(dir);
}

TEST(EvalCli, BadSuitesAndUsage) {
  const fs::path dir = TempDir("eval_bad");
  fs::create_directories(dir);
  std::ofstream(dir / "bad.yaml") << "groups:\n  - {name: a, kind: detection, scene: x.yaml}\n";
  auto run = RunPallet("eval " + (dir / "bad.yaml").string() + " --out " + dir.string());
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("bad.yaml:2:39: key 'groups[0].scene': no such scene file"),
            std::string::npos)
      << run.output;
  run = RunPallet("eval " + (dir / "missing.yaml").string() + " --out " + dir.string());
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("cannot open the suite file"), std::string::npos) << run.output;
  EXPECT_EQ(RunPallet("eval --out " + dir.string()).exit_code, 2);
  EXPECT_EQ(RunPallet("eval " + kSuites + "/smoke.yaml").exit_code, 2);  // no --out
  EXPECT_EQ(RunPallet("eval " + kSuites + "/smoke.yaml --out x --jobs 0").exit_code, 2);
  EXPECT_EQ(RunPallet("eval " + kSuites + "/smoke.yaml --out x --variants fast").exit_code, 2);
  run = RunPallet("eval " + kSuites + "/smoke.yaml --list");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("smoke ("), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("27 frames"), std::string::npos) << run.output;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pallet
