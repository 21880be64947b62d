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

TEST(EvalCli, TheSmokeSuiteMeetsItsRequirements) {
  const fs::path out = TempDir("eval_smoke");
  const auto run = RunPallet("eval " + kSuites + "/smoke.yaml --out " + out.string() + " --jobs 2");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(run.output.find("requirement not met"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("smoke: 16/16 frames"), std::string::npos) << run.output;
  const std::string md = ReadText((out / "summary.md").string());
  EXPECT_NE(md.find("Requirements: all met."), std::string::npos) << md;
  EXPECT_NE(md.find("Frames not as expected (full variant): 0"), std::string::npos) << md;
  const std::string csv = ReadText((out / "frames.csv").string());
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 16);
  EXPECT_TRUE(fs::exists(out / "plots" / "placement_smoke_short_placement.png"));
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
  EXPECT_NE(run.output.find("16 frames"), std::string::npos) << run.output;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pallet
