// The evaluation harness on a small suite rendered in memory: every frame is recorded (a failing
// one too), the statistics come from the truth, the requirements are checked, the outputs are
// written.
#include "pallet/eval/evaluation.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "../apps/run_pallet.h"
#include "pallet/eval/suite.h"

namespace pallet {
namespace {

namespace fs = std::filesystem;
using pallet::testing::ReadText;

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

// A nominal scene at one sample per pixel, so the test renders quickly.
const char kSuite[] = R"(
name: tiny
seed: 3
variants: [full, coarse_only]
groups:
  - name: faces
    kind: detection
    scene: {base: short_nominal.yaml, name: fast, camera: {supersampling: 1}}
    frames: 2
    jitter_mm: [20, 15, 15]
    jitter_yaw_deg: 2
    require: {min_detection_rate: 1, max_rms_mm: 0.5}
  - name: dark
    kind: detection
    scene: {base: short_nominal.yaml, name: dark, camera: {supersampling: 1}, lights: [],
            ambient: 0}
    require: {min_detection_rate: 1}
  - name: grid
    kind: placement
    scene: {base: short_nominal.yaml, name: fast, camera: {supersampling: 1}}
    lateral_mm: [0, 20]
    require: {max_change_rms_mm: 0.5}
)";

class EvaluationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_ = new Suite(ParseSuite(kSuite, "tiny.yaml", kScenes));
    EvaluationOptions options;
    options.jobs = 2;
    result_ = new EvaluationResult(RunSuite(*suite_, options, [](const EvaluationProgress& p) {
      EXPECT_LE(p.done, p.total);
      ++progress_calls_;
    }));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete suite_;
  }
  static const GroupSummary& Summary(int group, Variant variant) {
    for (const GroupSummary& s : result_->summaries) {
      if (s.group == group && s.variant == variant) return s;
    }
    ADD_FAILURE() << "no summary";
    return result_->summaries.front();
  }
  static Suite* suite_;
  static EvaluationResult* result_;
  static int progress_calls_;
};
Suite* EvaluationTest::suite_ = nullptr;
EvaluationResult* EvaluationTest::result_ = nullptr;
int EvaluationTest::progress_calls_ = 0;

TEST_F(EvaluationTest, EveryFrameIsRecordedWithEveryVariant) {
  EXPECT_EQ(CountFrames(*suite_), 2 + 1 + 2);
  EXPECT_EQ(progress_calls_, 5);
  ASSERT_EQ(result_->records.size(), 10u);
  for (const FrameRecord& r : result_->records) EXPECT_FALSE(r.status.empty());
  // In the suite's order, the variants of a frame together.
  EXPECT_EQ(result_->records[0].group, 0);
  EXPECT_EQ(result_->records[0].variant, Variant::kFull);
  EXPECT_EQ(result_->records[1].variant, Variant::kCoarseOnly);
  EXPECT_EQ(result_->records[9].group, 2);
}

TEST_F(EvaluationTest, TheJitteredPoseIsTheTruth) {
  const Eigen::Vector3d nominal(0, 0, 950);
  for (const FrameRecord& r : result_->records) {
    if (r.group != 0) continue;
    EXPECT_FALSE(r.offset_mm.isZero());
    EXPECT_LE(r.offset_mm.cwiseAbs().maxCoeff(), 20.0);
    EXPECT_NEAR((r.truth_mm - nominal - r.offset_mm).norm(), 0.0, 1e-6);
    EXPECT_NEAR(r.truth_angles.yaw_deg, r.offset_yaw_deg, 1e-6);
  }
  // The two frames differ in placement, texture and noise.
  EXPECT_NE(result_->records[0].offset_mm, result_->records[2].offset_mm);
  EXPECT_NE(result_->records[0].texture_seed, result_->records[2].texture_seed);
  EXPECT_NE(result_->records[0].noise_seed, result_->records[2].noise_seed);
}

TEST_F(EvaluationTest, AccuracyComesFromTheTruth) {
  const GroupSummary& full = Summary(0, Variant::kFull);
  EXPECT_EQ(full.frames, 2);
  EXPECT_EQ(full.correct, 2);
  ASSERT_EQ(full.accuracy.count, 2);
  for (int a = 0; a < 3; ++a) EXPECT_LT(full.accuracy.rms[a], 0.5) << a;
  // The RMS is that of the records' own errors.
  double sum2 = 0;
  for (const FrameRecord& r : result_->records) {
    if (r.group == 0 && r.variant == Variant::kFull) sum2 += r.ErrorMm().x() * r.ErrorMm().x();
  }
  EXPECT_NEAR(full.accuracy.rms[0], std::sqrt(sum2 / 2), 1e-9);
  // The coarse pose alone is no product result (low_confidence) but its error still counts in
  // the ablation, and it is worse than the refined one.
  const GroupSummary& coarse = Summary(0, Variant::kCoarseOnly);
  EXPECT_EQ(coarse.correct, 0);
  ASSERT_EQ(coarse.accuracy.count, 2);
  EXPECT_LT(coarse.accuracy.rms[2], 5.0);
  EXPECT_GT(coarse.accuracy.rms.at(0) + coarse.accuracy.rms[1] + coarse.accuracy.rms[2],
            full.accuracy.rms[0] + full.accuracy.rms[1] + full.accuracy.rms[2]);
  EXPECT_TRUE(full.failed_requirements.empty());
}

TEST_F(EvaluationTest, AFailingFrameCountsAgainstTheGroup) {
  const GroupSummary& dark = Summary(1, Variant::kFull);
  EXPECT_EQ(dark.frames, 1);
  EXPECT_EQ(dark.correct, 0);
  EXPECT_EQ(dark.accuracy.count, 0);
  const FrameRecord& r = result_->records[4];
  ASSERT_EQ(r.group, 1);
  EXPECT_EQ(r.status, "bad_input");
  EXPECT_FALSE(r.message.empty());
  ASSERT_EQ(dark.failed_requirements.size(), 1u);
  EXPECT_NE(dark.failed_requirements[0].find("detection rate 0.000 < 1.000"), std::string::npos);
  EXPECT_FALSE(result_->RequirementsMet());
}

// Each record carries the exposure of its window: the dark frame's is below the localizer's
// usable level, the nominal ones' above it.
TEST_F(EvaluationTest, RecordsTheWindowsExposure) {
  for (const FrameRecord& r : result_->records) {
    ASSERT_TRUE(std::isfinite(r.window_mean_grey)) << r.group << " " << r.frame;
    EXPECT_GE(r.window_mean_grey, 0.0);
    EXPECT_LE(r.window_mean_grey, 255.0);
    EXPECT_GE(r.window_saturated_share, 0.0);
    EXPECT_LE(r.window_saturated_share, 1.0);
    if (r.group == 0) {
      EXPECT_GT(r.window_mean_grey, LocalizerOptions().min_mean_grey);
    }
  }
  const FrameRecord& dark = result_->records[4];
  ASSERT_EQ(dark.group, 1);
  EXPECT_LT(dark.window_mean_grey, LocalizerOptions().min_mean_grey);
}

TEST_F(EvaluationTest, PlacementMeasuresTheChangeFromTheReference) {
  const GroupSummary& grid = Summary(2, Variant::kFull);
  EXPECT_TRUE(grid.reference_found);
  ASSERT_EQ(grid.change.count, 1);
  for (int a = 0; a < 3; ++a) EXPECT_LT(grid.change.rms[a], 0.5);
  const FrameRecord* reference = nullptr;
  const FrameRecord* moved = nullptr;
  for (const FrameRecord& r : result_->records) {
    if (r.group == 2 && r.variant == Variant::kFull)
      (r.offset_mm.isZero() ? reference : moved) = &r;
  }
  ASSERT_TRUE(reference && moved);
  EXPECT_NEAR(moved->truth_mm.x() - reference->truth_mm.x(), 20.0, 1e-6);
  const double change_error = (moved->estimate_mm.x() - reference->estimate_mm.x()) - 20.0;
  EXPECT_NEAR(grid.change.rms[0], std::abs(change_error), 1e-6);
}

TEST_F(EvaluationTest, WritesFramesSummaryAndPlots) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("eval_" + std::to_string(getpid()));
  ReportContext context;
  context.command = "pallet eval tiny.yaml";
  context.machine = "test machine";
  WriteEvaluation({*result_}, context, dir.string());
  const std::string csv = ReadText((dir / "frames.csv").string());
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 10);
  EXPECT_NE(csv.find("tiny,dark,detection,short,full,0,\"dark\""), std::string::npos);
  const std::string jsonl = ReadText((dir / "frames.jsonl").string());
  EXPECT_EQ(std::count(jsonl.begin(), jsonl.end(), '\n'), 10);
  const std::string md = ReadText((dir / "summary.md").string());
  EXPECT_NE(md.find("`pallet eval tiny.yaml`"), std::string::npos);
  EXPECT_NE(md.find("test machine"), std::string::npos);
  EXPECT_NE(md.find("| faces | detection | short | coarse_only |"), std::string::npos);
  EXPECT_NE(md.find("FAILED dark: detection rate"), std::string::npos);
  EXPECT_NE(md.find("expected found, got bad_input"), std::string::npos);
  EXPECT_NE(md.find("Found by the search window's exposure"), std::string::npos);
  EXPECT_NE(csv.find(",window_mean_grey,window_saturated_share,"), std::string::npos);
  EXPECT_NE(ReadText((dir / "summary.json").string()).find("\"requirements_met\": false"),
            std::string::npos);
  for (const char* plot : {"placement_tiny_grid.png", "errors_short.png", "detection_matrix.png",
                           "sigma_coverage.png", "stage_timings.png"}) {
    EXPECT_GT(fs::file_size(dir / "plots" / plot), 1000u) << plot;
  }
  fs::remove_all(dir);
}

// Frames kept in a folder are read back by the next run (the same images, so the same
// estimates), and made again when the suite asks for something else.
TEST(FramesDirectory, KeptFramesAreReadBack) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("frames_" + std::to_string(getpid()));
  const char kOne[] =
      "name: kept\ngroups:\n  - {name: one, kind: detection, frames: 1, jitter_mm: [10, 10, 10],\n"
      "     scene: {base: short_nominal.yaml, name: fast, camera: {supersampling: 1}}}\n";
  EvaluationOptions options;
  options.frames_directory = dir.string();
  const EvaluationResult first = RunSuite(ParseSuite(kOne, "kept.yaml", kScenes), options);
  ASSERT_EQ(first.records.size(), 1u);
  EXPECT_FALSE(first.records[0].frame_read);
  EXPECT_TRUE(fs::exists(dir / "kept" / "one" / "0000" / "left.png"));
  const EvaluationResult second = RunSuite(ParseSuite(kOne, "kept.yaml", kScenes), options);
  EXPECT_TRUE(second.records[0].frame_read);
  EXPECT_EQ(second.records[0].status, "found");
  // truth.json and rig.yaml keep 10 significant digits.
  EXPECT_LT((second.records[0].truth_mm - first.records[0].truth_mm).norm(), 1e-5);
  EXPECT_LT((second.records[0].estimate_mm - first.records[0].estimate_mm).norm(), 1e-3);
  // Another seed: another placement and noise, so the kept frame does not fit.
  const std::string other = std::string(kOne).replace(0, 11, "name: kept\nseed: 9\n");
  const EvaluationResult third = RunSuite(ParseSuite(other, "kept.yaml", kScenes), options);
  EXPECT_FALSE(third.records[0].frame_read);
  EXPECT_GT((third.records[0].truth_mm - first.records[0].truth_mm).norm(), 1e-3);
  fs::remove_all(dir);
}

// Summaries of made-up records: the counts and limits do not depend on rendering.
TEST(Summarise, CountsErrorsAndFalsePositivesAndChecksLimits) {
  Suite suite = ParseSuite(
      "groups:\n  - {name: neg, kind: detection, scene: short_empty_slot.yaml, expect: no_pallet,"
      " require: {max_false_found: 0, min_detection_rate: 0.5}}\n",
      "s.yaml", kScenes);
  std::vector<FrameRecord> records(4);
  records[0].status = "no_pallet";
  records[1].status = "found";
  records[1].has_estimate = true;
  records[2].status = "error";
  records[2].message = "the frame could not be rendered";
  records[3].status = "no_pallet";
  for (int i = 0; i < 4; ++i) {
    records[i].frame = i;
    records[i].expected = Status::kNoPallet;
  }
  const std::vector<GroupSummary> summaries = Summarise(suite, records);
  ASSERT_EQ(summaries.size(), 1u);
  const GroupSummary& s = summaries[0];
  EXPECT_EQ(s.frames, 4);
  EXPECT_EQ(s.correct, 2);
  EXPECT_EQ(s.false_found, 1);
  EXPECT_EQ(s.errors, 1);
  EXPECT_EQ(s.accuracy.count, 0);  // no pallet in the truth
  ASSERT_EQ(s.failed_requirements.size(), 1u);
  EXPECT_NE(s.failed_requirements[0].find("found on 1 frames"), std::string::npos);
}

// Issue 18's groups: the beam's edge against the truth of the rendered rack (moved by the
// jitter, with its look drawn per frame), and the volume check's verdicts, one frame each.
TEST(RackGroups, TheBeamsErrorAndTheVolumesVerdictComeFromTheTruth) {
  const Suite suite = ParseSuite(R"(
seed: 5
groups:
  - name: beam
    kind: beam
    scene: {base: short_empty_slot.yaml, name: beam, appearance: {rack_random: true}}
    frames: 2
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    require: {min_detection_rate: 1, max_rms_mm: 1.5, max_rms_yaw_deg: 0.2}
  - name: box
    kind: volume
    volume_mm: [830, 400, 1200]
    scene: {base: short_empty_slot.yaml, name: box,
            boxes: [{name: box, frame: rack, position_mm: [-100, -103, 700],
                     size_mm: [500, 350, 600]}]}
    expect: occupied
    require: {min_detection_rate: 1, max_false_free: 0}
  - name: flat_wall
    kind: volume
    volume_mm: [830, 400, 1200]
    scene: {base: short_empty_slot.yaml, name: flat,
            rack: {wall_material: {type: textureless, albedo: 0.5}}}
    expect: free
    require: {max_false_free: 0}
)",
                                 "rack.yaml", kScenes);
  EvaluationOptions options;
  options.jobs = 2;
  const EvaluationResult result = RunSuite(suite, options);
  ASSERT_EQ(result.records.size(), 4u);
  const Eigen::Vector3d nominal = NominalBeamEdgeM(PalletSide::kShort) * 1000.0;
  for (int i = 0; i < 2; ++i) {
    const FrameRecord& r = result.records[i];
    ASSERT_EQ(r.status, "found") << r.message;
    // The truth is the moved beam's edge at the expected x: about the nominal edge plus the
    // jitter's height and depth (the yaw and roll move it a little more).
    EXPECT_NEAR(r.truth_mm.x(), nominal.x(), 1e-9);
    EXPECT_NEAR(r.truth_mm.y(), nominal.y() + r.offset_mm.y(), 1.0);
    EXPECT_NEAR(r.truth_mm.z(), nominal.z() + r.offset_mm.z(), 3.0);
    EXPECT_NEAR(r.truth_angles.yaw_deg, r.offset_yaw_deg, 1e-6);
    EXPECT_LT(r.ErrorMm().cwiseAbs().maxCoeff(), 4.0);
    EXPECT_TRUE(std::isnan(r.sigma_mm.x()));
    EXPECT_GT(r.sigma_mm.y(), 0.0);
  }
  EXPECT_NE(result.records[0].offset_roll_deg, result.records[1].offset_roll_deg);
  const GroupSummary& beam = result.summaries[0];
  EXPECT_EQ(beam.correct, 2);
  EXPECT_TRUE(beam.failed_requirements.empty()) << beam.failed_requirements[0];
  // The box in the slot is occupied; the flat wall cannot be measured: not free, and so the
  // group that expected free fails its rate but not its false-free limit.
  EXPECT_EQ(result.records[2].status, "occupied") << result.records[2].message;
  EXPECT_GT(result.records[2].volume_object_mm, 100.0);
  EXPECT_EQ(result.records[3].status, "cannot_tell") << result.records[3].message;
  EXPECT_EQ(result.records[3].ExpectedText(), "free");
  EXPECT_FALSE(result.records[3].Correct());
  EXPECT_EQ(result.summaries[2].false_free, 0);
  EXPECT_TRUE(result.summaries[2].failed_requirements.empty());
  const std::string md = SummaryMarkdown({result}, ReportContext());
  EXPECT_NE(md.find("| box | volume |"), std::string::npos) << md;
  EXPECT_NE(md.find("0 free"), std::string::npos);
}

// With follow_hint, a frame whose result has a camera hint is taken again at the hinted exposure
// and the group is counted both ways.
TEST(RackGroups, FollowingTheHintTakesTheDimFrameAgain) {
  const Suite suite = ParseSuite(R"(
seed: 5
groups:
  - name: dim
    kind: volume
    volume_mm: [830, 400, 1200]
    scene: {base: short_empty_slot.yaml, name: dim,
            lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 250},
                     {name: ceiling, position_mm: [0, -3000, 500], intensity: 1400}]}
    expect: free
)",
                                 "rack.yaml", kScenes);
  EvaluationOptions options;
  const EvaluationResult first = RunSuite(suite, options);
  options.follow_hint = true;
  const EvaluationResult result = RunSuite(suite, options);
  ASSERT_EQ(result.records.size(), 1u);
  const FrameRecord& r = result.records[0];
  EXPECT_EQ(r.status, first.records[0].status);
  EXPECT_NE(r.status, "free") << r.message;
  EXPECT_GT(r.hint_factor, 2.0) << r.message;
  EXPECT_TRUE(first.records[0].after_hint_status.empty());
  ASSERT_FALSE(r.after_hint_status.empty());
  const GroupSummary& s = result.summaries[0];
  EXPECT_EQ(s.hinted, 1);
  EXPECT_EQ(s.correct, 0);
  EXPECT_EQ(s.correct_following_hint, r.after_hint_status == "free" ? 1 : 0);
  EXPECT_EQ(first.summaries[0].hinted, 0);
  const std::string md = SummaryMarkdown({result}, ReportContext());
  EXPECT_NE(md.find("Following the camera hint"), std::string::npos) << md;
  EXPECT_EQ(SummaryMarkdown({first}, ReportContext()).find("Following the camera hint"),
            std::string::npos);
}

// A volume group counts the frames called free that are not, and checks its limit.
TEST(Summarise, CountsFalseFreeVolumes) {
  Suite suite = ParseSuite(
      "groups:\n  - {name: v, kind: volume, scene: short_empty_slot.yaml, volume_mm: [800, 400, "
      "1200], expect: occupied, require: {max_false_free: 0}}\n",
      "s.yaml", kScenes);
  std::vector<FrameRecord> records(3);
  const char* statuses[] = {"occupied", "free", "cannot_tell"};
  for (int i = 0; i < 3; ++i) {
    records[i].frame = i;
    records[i].status = statuses[i];
    records[i].expected_verdict = "occupied";
  }
  const std::vector<GroupSummary> summaries = Summarise(suite, records);
  ASSERT_EQ(summaries.size(), 1u);
  EXPECT_EQ(summaries[0].correct, 1);
  EXPECT_EQ(summaries[0].false_free, 1);
  EXPECT_EQ(summaries[0].false_found, 0);
  ASSERT_EQ(summaries[0].failed_requirements.size(), 1u);
  EXPECT_NE(summaries[0].failed_requirements[0].find("free on 1 frames"), std::string::npos);
}

}  // namespace
}  // namespace pallet
