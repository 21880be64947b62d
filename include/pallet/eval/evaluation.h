#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pallet/core/status.h"
#include "pallet/eval/suite.h"
#include "pallet/locate/localizer.h"
#include "pallet/rack/beam.h"
#include "pallet/rack/volume.h"

namespace pallet {

// One frame of a suite, localised with one variant.
struct FrameRecord {
  int group = 0;  // index into Suite::groups
  Variant variant = Variant::kFull;
  int frame = 0;  // index within the group
  std::string scene;
  uint64_t noise_seed = 0;
  uint64_t texture_seed = 0;
  // The pallet's offset from the scene's pose (camera frame) and extra yaw of this frame.
  Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();
  double offset_yaw_deg = 0.0;
  double offset_roll_deg = 0.0;  // beam and volume groups: the rack's roll
  Status expected = Status::kFound;
  // A volume group's expected verdict ("free", "occupied", "cannot_tell"); empty otherwise.
  std::string expected_verdict;
  bool volume_empty = false;  // a volume group's SuiteGroup::volume_empty
  // The localizer's (beam locator's, volume check's) status, or "error" with the message when the
  // frame could not be made or localised at all (it still counts, as a frame that is not what was
  // expected).
  std::string status;
  std::string message;
  bool truth_present = false;
  Eigen::Vector3d truth_mm = Eigen::Vector3d::Zero();  // pallet origin in the camera frame
  YawPitchRoll truth_angles;
  bool has_estimate = false;
  Eigen::Vector3d estimate_mm = Eigen::Vector3d::Zero();
  YawPitchRoll estimate_angles;
  Eigen::Vector3d sigma_mm = Eigen::Vector3d::Zero();
  double sigma_yaw_deg = 0.0;
  double score = 0.0;
  bool frame_read = false;  // read from EvaluationOptions::frames_directory, not rendered
  double render_ms = 0.0;
  double localize_ms = 0.0;  // wall clock of Localize (timing groups: median of the repeats)
  StageTimings stages;
  // The left image over the localizer's search window (NaN where it had none), as the
  // localizer measures it (LocalizeResult::camera_hint): its mean grey level on the 8-bit scale
  // and its share of saturated pixels, the frame's exposure as issue 15's range states it.
  double window_mean_grey = std::nan("");
  double window_saturated_share = std::nan("");
  // Beam groups: the estimate and the truth are the beam's top front edge where it crosses the
  // camera's x of the expected edge (x is the same by construction and has no sigma: NaN), the
  // angles the beam frame's. Volume groups: the share of the volume's image seen through and the
  // size of the largest object (mm, 0 for none).
  double volume_seen_share = std::nan("");
  double volume_object_mm = 0.0;
  // Beam and volume groups: the exposure factor of the result's camera hint (0: no hint) and,
  // with EvaluationOptions::follow_hint, the status and message of the frame taken again at that
  // exposure (empty when not taken).
  double hint_factor = 0.0;
  std::string after_hint_status;
  std::string after_hint_message;

  // What was expected, as the status is written: the verdict, or ToString(expected).
  std::string ExpectedText() const {
    return expected_verdict.empty() ? ToString(expected) : expected_verdict;
  }
  bool Correct() const { return status == ExpectedText(); }
  bool Found() const { return status == ToString(Status::kFound); }
  // Whether the frame's error counts in the accuracy: a pose was expected (found, or
  // outside_envelope, which reports the pose) and the truth has the pallet; the full product
  // must give the expected status, an ablation variant's pose counts whatever its status (the
  // coarse pose alone is low_confidence by design).
  bool CountsForAccuracy() const {
    const bool pose_expected = expected == Status::kFound || expected == Status::kOutsideEnvelope;
    return truth_present && pose_expected && has_estimate &&
           (Correct() || variant != Variant::kFull);
  }
  // estimate - truth; meaningful when found with a pallet in the truth.
  Eigen::Vector3d ErrorMm() const { return estimate_mm - truth_mm; }
  double YawErrorDeg() const { return estimate_angles.yaw_deg - truth_angles.yaw_deg; }
};

// Per-axis statistics of errors (x, y, z in mm, then yaw in deg).
struct AxisStats {
  int count = 0;
  std::array<double, 4> rms{};
  std::array<double, 4> mean{};
  std::array<double, 4> worst{};  // largest magnitude
  std::array<double, 4> std_dev{};
};

// What a group gave with one variant.
struct GroupSummary {
  int group = 0;
  Variant variant = Variant::kFull;
  int frames = 0;
  int correct = 0;      // status as expected
  int found = 0;        // status found
  int false_found = 0;  // found where the truth has no usable pallet (expected is not found)
  int false_free = 0;   // volume: free where it is not
  int errors = 0;       // frames that could not be made or localised
  // With EvaluationOptions::follow_hint: the frames with a camera hint, and the group's frames
  // as a camera that follows the hint gives them (a hinted frame counts by its second take):
  // as expected, and free where the volume is not.
  int hinted = 0;
  int correct_following_hint = 0;
  int false_free_following_hint = 0;
  std::vector<std::pair<std::string, int>> status_counts;
  // Frames that CountsForAccuracy: estimate - truth. For a repeatability group, the
  // errors' std_dev is the spread of the estimates (the truth does not move).
  AxisStats accuracy;
  // Share of the axis errors (x, y, z, yaw pooled) within k reported sigma, k = 1, 2, 3.
  std::array<double, 3> within_sigma{};
  // Placement: the estimated change from the reference frame against the true change.
  AxisStats change;
  bool reference_found = false;
  // Timing: the median and the 90th percentile of Localize, and each stage's median (ms).
  double median_ms = 0.0;
  double p90_ms = 0.0;
  std::vector<std::pair<std::string, double>> stage_median_ms;
  // The group's requirements (see GroupRequirements): one line per limit that is not met.
  std::vector<std::string> failed_requirements;
};

struct EvaluationOptions {
  int jobs = 1;  // frames rendered and localised at once (timing groups run alone)
  LocalizerOptions localizer;
  BeamOptions beam;      // beam groups (the expected edge is the group's)
  VolumeOptions volume;  // volume groups (its own BeamOptions for the beam under the box)
  // When set, each frame is kept in <frames_directory>/<suite>/<group>/<frame> as
  // WriteRenderedFrame writes it, and read from there instead of rendered when it is there and
  // was made for the same scene name, seeds and placement (eval_key.txt). Clear the folder when
  // a scene file changes.
  std::string frames_directory;
  // Beam and volume groups: a frame whose result carries a camera hint is rendered again with
  // the sensor's exposure times the hint's factor (the frame a camera that follows the hint takes
  // next, the same scene and noise seed) and checked again (FrameRecord::after_hint_status).
  bool follow_hint = false;
};

struct EvaluationProgress {
  int done = 0;
  int total = 0;
  double elapsed_s = 0.0;
  const FrameRecord* last = nullptr;  // the frame just finished (its first variant)
};

struct EvaluationResult {
  Suite suite;
  std::vector<FrameRecord> records;  // grouped by frame, then variant, in the suite's order
  std::vector<GroupSummary> summaries;
  double wall_s = 0.0;
  bool RequirementsMet() const;
};

// Renders every frame of the suite, localises it with every variant, and summarises. Never
// throws for a frame: a frame that fails is a record with status "error". `progress` (if set)
// is called after every frame, from one thread at a time.
EvaluationResult RunSuite(const Suite& suite, const EvaluationOptions& options,
                          const std::function<void(const EvaluationProgress&)>& progress = {});

// The number of frames RunSuite renders.
int CountFrames(const Suite& suite);

// The summaries of records (also checks the groups' requirements).
std::vector<GroupSummary> Summarise(const Suite& suite, const std::vector<FrameRecord>& records);

// Outputs, into `directory` (created): frames.csv, frames.jsonl, summary.md, summary.json and
// plots/*.png. `command` and `machine` are quoted in the summary. Throws InputError when it
// cannot write.
struct ReportContext {
  std::string command;
  std::string machine;
  int jobs = 1;
};
void WriteEvaluation(const std::vector<EvaluationResult>& results, const ReportContext& context,
                     const std::string& directory);

// The Markdown summary of the results (what summary.md holds).
std::string SummaryMarkdown(const std::vector<EvaluationResult>& results,
                            const ReportContext& context);

}  // namespace pallet
