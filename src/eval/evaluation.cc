// The evaluation harness: a suite's frames are rendered, localised with each variant and
// compared with their ground truth.
#include "pallet/eval/evaluation.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "../core/statistics.h"
#include "../core/steady_clock.h"
#include "pallet/synth/renderer.h"

namespace pallet {
namespace {

namespace fs = std::filesystem;

// One frame to render: which scene, where the pallet goes, which seeds.
struct FrameJob {
  int group = 0;
  int frame = 0;
  int scene = 0;
  Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();
  double offset_yaw_deg = 0.0;
  double offset_roll_deg = 0.0;  // beam and volume groups: the rack's
  uint64_t noise_seed = 0;
  uint64_t texture_seed = 0;
};

// A seed that differs for every (suite seed, group, frame) and is not correlated between them.
uint64_t MixSeed(uint64_t seed, uint64_t group, uint64_t frame) {
  uint64_t x = seed * 0x9E3779B97F4A7C15ull + group * 0xBF58476D1CE4E5B9ull + frame + 1;
  x ^= x >> 31;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 29;
  return x & 0x7FFFFFFFull;  // scene texture seeds are read as non-negative ints
}

std::vector<FrameJob> MakeJobs(const Suite& suite, int g) {
  const SuiteGroup& group = suite.groups[g];
  std::vector<FrameJob> jobs;
  auto add = [&](int scene, const Eigen::Vector3d& offset_mm, double yaw_deg,
                 double roll_deg = 0.0) {
    FrameJob job;
    job.group = g;
    job.frame = static_cast<int>(jobs.size());
    job.scene = scene;
    job.offset_mm = offset_mm;
    job.offset_yaw_deg = yaw_deg;
    job.offset_roll_deg = roll_deg;
    job.noise_seed = MixSeed(suite.seed, g, job.frame);
    const uint64_t base_texture = group.scenes[scene].texture_seed;
    job.texture_seed = group.vary_texture ? MixSeed(suite.seed + 7, g, job.frame) : base_texture;
    jobs.push_back(job);
  };
  switch (group.kind) {
    case GroupKind::kDetection:
    case GroupKind::kBeam:
    case GroupKind::kVolume: {
      const bool rack = group.kind != GroupKind::kDetection;
      std::mt19937_64 rng(MixSeed(suite.seed, g, 1u << 20));
      std::uniform_real_distribution<double> unit(-1.0, 1.0);
      for (size_t s = 0; s < group.scenes.size(); ++s) {
        for (int f = 0; f < group.frames; ++f) {
          const Eigen::Vector3d draw(unit(rng), unit(rng), unit(rng));
          const double yaw = group.jitter_yaw_deg * unit(rng);
          const double roll = rack ? group.jitter_roll_deg * unit(rng) : 0.0;
          add(static_cast<int>(s), group.jitter_mm.cwiseProduct(draw), yaw, roll);
        }
      }
      break;
    }
    case GroupKind::kRepeatability:
    case GroupKind::kTiming:
      for (int f = 0; f < group.frames; ++f) add(0, Eigen::Vector3d::Zero(), 0.0);
      break;
    case GroupKind::kPlacement: {
      // The reference first, then the lateral x vertical grid, then the depth line.
      std::vector<Eigen::Vector3d> points{Eigen::Vector3d::Zero()};
      for (double y : group.vertical_mm) {
        for (double x : group.lateral_mm) {
          if (x != 0.0 || y != 0.0) points.emplace_back(x, y, 0.0);
        }
      }
      for (double z : group.depth_mm) {
        if (z != 0.0) points.emplace_back(0.0, 0.0, z);
      }
      for (const Eigen::Vector3d& p : points) {
        for (int f = 0; f < group.frames; ++f) add(0, p, 0.0);
      }
      break;
    }
  }
  return jobs;
}

// The scene of a job: the pallet moved and turned (the rack follows it up and down, so it still
// stands on its beam), the texture seed set. In a beam or volume group the rack moves and turns
// about its origin, and the pallet with it (the boxes in the rack's frame follow it).
Scene JobScene(const Scene& base, const FrameJob& job, GroupKind kind) {
  Scene scene = base;
  scene.texture_seed = job.texture_seed;
  if (IsRackGroup(kind)) {
    MoveRack(job.offset_mm, job.offset_yaw_deg, job.offset_roll_deg, &scene);
  } else if (scene.pallet.present) {
    YawPitchRoll angles = YawPitchRollFromRotation(scene.pallet.camera_from_pallet.linear());
    angles.yaw_deg += job.offset_yaw_deg;
    scene.pallet.camera_from_pallet = PoseFromMillimetresAndDegrees(
        scene.pallet.camera_from_pallet.translation() * 1000.0 + job.offset_mm, angles);
    scene.rack.camera_from_rack.translation().y() += job.offset_mm.y() / 1000.0;
  }
  scene.Check();
  return scene;
}

// What a kept frame was made from: it is reused only for the same.
std::string JobKey(const Scene& scene, const FrameJob& job) {
  std::ostringstream key;
  key.precision(17);
  key << "scene " << scene.name << " from " << scene.source_path << "\nnoise_seed "
      << job.noise_seed << "\ntexture_seed " << job.texture_seed << "\noffset_mm "
      << job.offset_mm.x() << " " << job.offset_mm.y() << " " << job.offset_mm.z()
      << "\noffset_yaw_deg " << job.offset_yaw_deg << "\n";
  if (job.offset_roll_deg != 0.0) key << "offset_roll_deg " << job.offset_roll_deg << "\n";
  return key.str();
}

std::string ReadKey(const fs::path& directory) {
  std::ifstream file(directory / "eval_key.txt", std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

std::string Slug(const std::string& text) {
  std::string out;
  for (char c : text) out += std::isalnum(static_cast<unsigned char>(c)) || c == '-' ? c : '_';
  return out;
}

LocalizerOptions VariantOptions(const LocalizerOptions& base, Variant variant) {
  LocalizerOptions options = base;
  if (variant == Variant::kCoarseOnly) options.refinement.enabled = false;
  if (variant == Variant::kNoSubpixel) options.stereo.disparity.subpixel_refinement = false;
  return options;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void FillEstimate(const FrameRecord& base, const LocalizeResult& result, FrameRecord* record) {
  *record = base;
  record->status = ToString(result.status);
  record->message = result.message;
  if (!result.pallets.empty()) {
    const PalletEstimate& p = result.pallets[0];
    record->has_estimate = true;
    record->estimate_mm = p.camera_from_pallet.translation() * 1000.0;
    record->estimate_angles = p.angles;
    record->sigma_mm = p.sigma_position_m * 1000.0;
    record->sigma_yaw_deg = p.sigma_yaw_deg;
    record->score = p.score;
  }
  record->stages = result.timings;
}

// The expected edge of a beam or volume group: the group's, or the side's nominal slot.
Eigen::Vector3d ExpectedEdgeM(const SuiteGroup& group, const EnvelopeOptions& envelope) {
  if (group.expected_edge_mm.allFinite()) return group.expected_edge_mm / 1000.0;
  return NominalBeamEdgeM(group.side, envelope);
}

// A beam or volume group's frame: the beam located (and the volume checked on it). The beam's
// truth is its top front edge where the edge crosses the camera's x of the expected edge, where
// the locator puts the beam frame's origin.
void CheckRack(const SuiteGroup& group, const RenderedFrame& frame,
               const EvaluationOptions& options, FrameRecord* record) {
  const Eigen::Vector3d expected = ExpectedEdgeM(group, options.localizer.envelope);
  record->truth_present = frame.rack_present;
  if (frame.rack_present) {
    const Pose& beam = frame.camera_from_beam;
    const Eigen::Vector3d axis = beam.linear().col(0);
    record->truth_mm =
        (beam.translation() + axis * ((expected.x() - beam.translation().x()) / axis.x())) * 1000.0;
    record->truth_angles = YawPitchRollFromRotation(beam.linear());
  }
  const SteadyClock::time_point start = SteadyClock::now();
  BeamResult beam;
  if (group.kind == GroupKind::kBeam) {
    BeamOptions beam_options = options.beam;
    beam_options.expected_edge_m = expected;
    beam = BeamLocator(frame.rig, beam_options).Locate(frame.left, frame.right);
    record->status = ToString(beam.status);
    record->message = beam.message;
    record->stages = beam.timings;
    if (beam.camera_hint.present) record->hint_factor = beam.camera_hint.exposure_factor;
  } else {
    const VolumeChecker checker(frame.rig, options.volume);
    const VolumeResult r =
        checker.CheckOnBeam(frame.left, frame.right, group.volume_mm / 1000.0, expected);
    record->status = ToString(r.status);
    record->message = r.message;
    record->volume_seen_share = r.seen_share;
    if (!r.objects.empty()) record->volume_object_mm = r.objects[0].size_mm.maxCoeff();
    record->stages = r.timings;
    if (r.camera_hint.present) record->hint_factor = r.camera_hint.exposure_factor;
    if (r.on_beam) beam = r.beam;
  }
  record->localize_ms = MsSince(start);
  if (beam.status == Status::kFound) {
    record->has_estimate = true;
    record->estimate_mm = beam.edge_m * 1000.0;
    record->estimate_angles = beam.angles;
    record->sigma_mm = {std::nan(""), beam.height_sigma_mm, beam.depth_sigma_mm};
    record->sigma_yaw_deg = beam.yaw_sigma_deg;
  }
}

// Renders a job's frame and localises it with every variant: one record per variant.
std::vector<FrameRecord> RunJob(const Suite& suite, const FrameJob& job,
                                const EvaluationOptions& options) {
  const SuiteGroup& group = suite.groups[job.group];
  FrameRecord base;
  base.group = job.group;
  base.frame = job.frame;
  base.scene = group.scenes[job.scene].name;
  base.noise_seed = job.noise_seed;
  base.texture_seed = job.texture_seed;
  base.offset_mm = job.offset_mm;
  base.offset_yaw_deg = job.offset_yaw_deg;
  base.offset_roll_deg = job.offset_roll_deg;
  base.expected = group.expected;
  if (group.kind == GroupKind::kVolume) {
    base.expected_verdict = group.expected_volume;
    base.volume_empty = group.volume_empty;
  }
  std::vector<FrameRecord> records(suite.variants.size(), base);
  RenderedFrame frame;
  try {
    const SteadyClock::time_point start = SteadyClock::now();
    const Scene& scene = group.scenes[job.scene];
    const std::string key = JobKey(scene, job);
    fs::path kept;
    if (!options.frames_directory.empty()) {
      char frame_name[32];
      std::snprintf(frame_name, sizeof(frame_name), "%04d", job.frame);
      kept = fs::path(options.frames_directory) / Slug(suite.name) / Slug(group.name) / frame_name;
      if (ReadKey(kept) == key) {
        frame = ReadRenderedFrame(kept.string());
        base.frame_read = true;
      }
    }
    if (!base.frame_read) {
      frame = RenderStereoFrame(JobScene(scene, job, group.kind), job.noise_seed);
      if (!kept.empty()) {
        WriteRenderedFrame(frame, kept.string());
        std::ofstream(kept / "eval_key.txt") << key;
      }
    }
    base.render_ms = MsSince(start);
  } catch (const std::exception& e) {
    for (FrameRecord& r : records) {
      r.status = "error";
      r.message = std::string("the frame could not be made: ") + e.what();
    }
    return records;
  }
  if (IsRackGroup(group.kind)) {
    // The localizer's variants do not apply: every variant gets the same record.
    try {
      CheckRack(group, frame, options, &base);
      if (options.follow_hint && base.hint_factor > 0) {
        Scene again = JobScene(group.scenes[job.scene], job, group.kind);
        again.sensor.exposure_ms *= base.hint_factor;
        FrameRecord second = base;
        CheckRack(group, RenderStereoFrame(again, job.noise_seed), options, &second);
        base.after_hint_status = second.status;
        base.after_hint_message = second.message;
      }
    } catch (const std::exception& e) {
      base.status = "error";
      base.message = std::string("the check failed: ") + e.what();
    }
    for (size_t v = 0; v < suite.variants.size(); ++v) {
      records[v] = base;
      records[v].variant = suite.variants[v];
    }
    return records;
  }
  base.truth_present = frame.pallet_present;
  if (frame.pallet_present) {
    base.truth_mm = frame.camera_from_pallet.translation() * 1000.0;
    base.truth_angles = YawPitchRollFromRotation(frame.camera_from_pallet.linear());
  }
  for (size_t v = 0; v < suite.variants.size(); ++v) {
    FrameRecord& record = records[v];
    record = base;
    record.variant = suite.variants[v];
    try {
      const Localizer localizer(frame.rig, VariantOptions(options.localizer, record.variant));
      const int repeats = group.kind == GroupKind::kTiming ? group.timing_repeats : 1;
      std::vector<double> total_ms;
      std::map<std::string, std::vector<double>> stage_ms;
      std::vector<std::string> stage_order;
      for (int i = 0; i < repeats; ++i) {
        const SteadyClock::time_point start = SteadyClock::now();
        const LocalizeResult result = localizer.Localize(frame.left, frame.right, group.side);
        total_ms.push_back(MsSince(start));
        if (i == 0) {
          FillEstimate(base, result, &record);
          // The localizer's own measure of its window's exposure.
          if (!result.camera_hint.exposure_region_px.empty()) {
            record.window_mean_grey = result.camera_hint.mean_grey;
            record.window_saturated_share = result.camera_hint.saturated_share;
          }
        }
        for (const auto& [stage, ms] : result.timings.stages_ms) {
          if (!stage_ms.count(stage)) stage_order.push_back(stage);
          stage_ms[stage].push_back(ms);
        }
      }
      record.variant = suite.variants[v];
      record.localize_ms = Median(total_ms);
      record.stages = StageTimings();
      for (const std::string& stage : stage_order)
        record.stages.Add(stage, Median(stage_ms[stage]));
    } catch (const std::exception& e) {
      record.status = "error";
      record.message = std::string("the localizer failed: ") + e.what();
    }
  }
  return records;
}

using Sample = std::array<double, 4>;  // x, y, z (mm), yaw (deg)

AxisStats Stats(const std::vector<Sample>& samples) {
  AxisStats stats;
  stats.count = static_cast<int>(samples.size());
  if (samples.empty()) return stats;
  for (int a = 0; a < 4; ++a) {
    double sum = 0, sum2 = 0, worst = 0;
    for (const Sample& s : samples) {
      sum += s[a];
      sum2 += s[a] * s[a];
      worst = std::max(worst, std::abs(s[a]));
    }
    const double n = static_cast<double>(samples.size());
    stats.mean[a] = sum / n;
    stats.rms[a] = std::sqrt(sum2 / n);
    stats.worst[a] = worst;
    double var = 0;
    for (const Sample& s : samples) var += (s[a] - stats.mean[a]) * (s[a] - stats.mean[a]);
    stats.std_dev[a] = samples.size() > 1 ? std::sqrt(var / (n - 1)) : 0.0;
  }
  return stats;
}

Sample ErrorSample(const FrameRecord& r) {
  const Eigen::Vector3d e = r.ErrorMm();
  return {e.x(), e.y(), e.z(), r.YawErrorDeg()};
}

std::string Format(const char* format, double value, double limit) {
  char text[160];
  std::snprintf(text, sizeof(text), format, value, limit);
  return text;
}

void CheckRequirements(const SuiteGroup& group, GroupSummary* s) {
  const GroupRequirements& q = group.require;
  std::vector<std::string>& failed = s->failed_requirements;
  static const char* kAxis[] = {"x", "y", "z"};
  if (!std::isnan(q.min_detection_rate)) {
    const double rate = s->frames ? static_cast<double>(s->correct) / s->frames : 0.0;
    if (rate < q.min_detection_rate) {
      failed.push_back(Format("detection rate %.3f < %.3f", rate, q.min_detection_rate));
    }
  }
  if (q.max_false_found >= 0 && s->false_found > q.max_false_found) {
    failed.push_back(Format("found on %.0f frames without a usable pallet (at most %.0f)",
                            s->false_found, q.max_false_found));
  }
  if (q.max_false_free >= 0 && s->false_free > q.max_false_free) {
    failed.push_back(Format("free on %.0f frames whose volume is not (at most %.0f)", s->false_free,
                            q.max_false_free));
  }
  const bool need_accuracy = !std::isnan(q.max_rms_mm[0]) || !std::isnan(q.max_rms_mm[1]) ||
                             !std::isnan(q.max_rms_mm[2]) || !std::isnan(q.max_worst_mm) ||
                             !std::isnan(q.max_rms_yaw_deg) || !std::isnan(q.min_within_2sigma) ||
                             !std::isnan(q.max_std_mm);
  if (need_accuracy && s->accuracy.count == 0) {
    failed.push_back("no frame was found, so its accuracy cannot be measured");
  }
  for (int a = 0; a < 3 && s->accuracy.count > 0; ++a) {
    if (!std::isnan(q.max_rms_mm[a]) && s->accuracy.rms[a] > q.max_rms_mm[a]) {
      failed.push_back(std::string(kAxis[a]) +
                       Format(" RMS error %.3f mm > %.3f mm", s->accuracy.rms[a], q.max_rms_mm[a]));
    }
    if (!std::isnan(q.max_worst_mm) && s->accuracy.worst[a] > q.max_worst_mm) {
      failed.push_back(std::string(kAxis[a]) + Format(" worst error %.3f mm > %.3f mm",
                                                      s->accuracy.worst[a], q.max_worst_mm));
    }
    if (!std::isnan(q.max_std_mm) && s->accuracy.std_dev[a] > q.max_std_mm) {
      failed.push_back(std::string(kAxis[a]) + Format(" standard deviation %.3f mm > %.3f mm",
                                                      s->accuracy.std_dev[a], q.max_std_mm));
    }
  }
  if (!std::isnan(q.max_rms_yaw_deg) && s->accuracy.count > 0 &&
      s->accuracy.rms[3] > q.max_rms_yaw_deg) {
    failed.push_back(
        Format("yaw RMS error %.4f deg > %.4f deg", s->accuracy.rms[3], q.max_rms_yaw_deg));
  }
  if (!std::isnan(q.min_within_2sigma) && s->accuracy.count > 0 &&
      s->within_sigma[1] < q.min_within_2sigma) {
    failed.push_back(
        Format("share within 2 sigma %.3f < %.3f", s->within_sigma[1], q.min_within_2sigma));
  }
  if (!std::isnan(q.max_change_rms_mm)) {
    if (s->change.count == 0) {
      failed.push_back("no placement change could be measured (reference or grid not found)");
    }
    for (int a = 0; a < 3 && s->change.count > 0; ++a) {
      if (s->change.rms[a] > q.max_change_rms_mm) {
        failed.push_back(std::string(kAxis[a]) +
                         Format(" RMS error of the change %.3f mm > %.3f mm", s->change.rms[a],
                                q.max_change_rms_mm));
      }
    }
  }
}

}  // namespace

int CountFrames(const Suite& suite) {
  int n = 0;
  for (size_t g = 0; g < suite.groups.size(); ++g) {
    n += static_cast<int>(MakeJobs(suite, static_cast<int>(g)).size());
  }
  return n;
}

bool EvaluationResult::RequirementsMet() const {
  for (const GroupSummary& s : summaries) {
    if (!s.failed_requirements.empty()) return false;
  }
  return true;
}

std::vector<GroupSummary> Summarise(const Suite& suite, const std::vector<FrameRecord>& records) {
  std::vector<GroupSummary> summaries;
  for (size_t g = 0; g < suite.groups.size(); ++g) {
    const SuiteGroup& group = suite.groups[g];
    for (Variant variant : suite.variants) {
      GroupSummary s;
      s.group = static_cast<int>(g);
      s.variant = variant;
      std::vector<const FrameRecord*> mine;
      for (const FrameRecord& r : records) {
        if (r.group == s.group && r.variant == variant) mine.push_back(&r);
      }
      std::map<std::string, int> counts;
      std::vector<Sample> errors;
      std::array<int, 3> within{};
      int sigma_samples = 0;
      std::vector<double> total_ms;
      std::map<std::string, std::vector<double>> stage_ms;
      std::vector<std::string> stage_order;
      const FrameRecord* reference = nullptr;
      for (const FrameRecord* r : mine) {
        ++s.frames;
        ++counts[r->status];
        s.correct += r->Correct();
        s.found += r->Found();
        s.errors += r->status == "error";
        if (r->Found() && r->ExpectedText() != ToString(Status::kFound)) ++s.false_found;
        // (A free on an empty slot is not a false free, even where the group expects
        // cannot_tell: that is the detection rate's to count.)
        if (r->status == "free" && !r->volume_empty) ++s.false_free;
        const bool taken_again = !r->after_hint_status.empty();
        const std::string& final_status = taken_again ? r->after_hint_status : r->status;
        s.hinted += taken_again;
        s.correct_following_hint += final_status == r->ExpectedText();
        // (A hinted frame was not free: hints come with cannot_tell and low_confidence.)
        s.false_free_following_hint += final_status == "free" && !r->volume_empty;
        if (r->status != "error") {
          total_ms.push_back(r->localize_ms);
          for (const auto& [stage, ms] : r->stages.stages_ms) {
            if (!stage_ms.count(stage)) stage_order.push_back(stage);
            stage_ms[stage].push_back(ms);
          }
        }
        if (r->CountsForAccuracy()) {
          const Sample e = ErrorSample(*r);
          errors.push_back(e);
          const Sample sigma{r->sigma_mm.x(), r->sigma_mm.y(), r->sigma_mm.z(), r->sigma_yaw_deg};
          for (int a = 0; a < 4; ++a) {
            if (std::isnan(sigma[a])) continue;  // an axis without a sigma (a beam's x)
            ++sigma_samples;
            for (int k = 0; k < 3; ++k) within[k] += std::abs(e[a]) <= (k + 1) * sigma[a];
          }
        }
        if (group.kind == GroupKind::kPlacement && r->offset_mm.isZero() && !reference) {
          reference = r;
        }
      }
      for (const auto& [status, n] : counts) s.status_counts.emplace_back(status, n);
      s.accuracy = Stats(errors);
      for (int k = 0; k < 3; ++k) {
        s.within_sigma[k] = sigma_samples ? static_cast<double>(within[k]) / sigma_samples : 0.0;
      }
      if (group.kind == GroupKind::kPlacement && reference && reference->CountsForAccuracy()) {
        s.reference_found = true;
        std::vector<Sample> changes;
        for (const FrameRecord* r : mine) {
          if (r == reference || !r->CountsForAccuracy()) continue;
          const Eigen::Vector3d est = r->estimate_mm - reference->estimate_mm;
          const Eigen::Vector3d truth = r->truth_mm - reference->truth_mm;
          const Eigen::Vector3d e = est - truth;
          const double yaw = (r->estimate_angles.yaw_deg - reference->estimate_angles.yaw_deg) -
                             (r->truth_angles.yaw_deg - reference->truth_angles.yaw_deg);
          changes.push_back({e.x(), e.y(), e.z(), yaw});
        }
        s.change = Stats(changes);
      }
      s.median_ms = Median(total_ms);
      s.p90_ms = Percentile(total_ms, 0.9);
      for (const std::string& stage : stage_order) {
        s.stage_median_ms.emplace_back(stage, Median(stage_ms[stage]));
      }
      // The product is judged; a run of one variant (an ablation on its own) is judged too.
      if (variant == Variant::kFull || suite.variants.size() == 1) CheckRequirements(group, &s);
      summaries.push_back(std::move(s));
    }
  }
  return summaries;
}

EvaluationResult RunSuite(const Suite& suite, const EvaluationOptions& options,
                          const std::function<void(const EvaluationProgress&)>& progress) {
  const SteadyClock::time_point start = SteadyClock::now();
  std::vector<FrameJob> parallel, serial;
  for (size_t g = 0; g < suite.groups.size(); ++g) {
    for (const FrameJob& job : MakeJobs(suite, static_cast<int>(g))) {
      (suite.groups[g].kind == GroupKind::kTiming ? serial : parallel).push_back(job);
    }
  }
  std::vector<FrameJob> jobs = parallel;
  jobs.insert(jobs.end(), serial.begin(), serial.end());
  std::vector<std::vector<FrameRecord>> done(jobs.size());
  std::mutex mutex;
  int finished = 0;
  auto finish = [&](size_t i, std::vector<FrameRecord> records) {
    std::lock_guard<std::mutex> lock(mutex);
    done[i] = std::move(records);
    ++finished;
    if (progress) {
      EvaluationProgress p;
      p.done = finished;
      p.total = static_cast<int>(jobs.size());
      p.elapsed_s = MsSince(start) / 1000.0;
      p.last = done[i].empty() ? nullptr : &done[i][0];
      progress(p);
    }
  };
  std::atomic<size_t> next{0};
  auto worker = [&]() {
    for (size_t i = next++; i < parallel.size(); i = next++) {
      finish(i, RunJob(suite, jobs[i], options));
    }
  };
  const int threads = std::max(1, std::min<int>(options.jobs, static_cast<int>(parallel.size())));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  for (size_t i = parallel.size(); i < jobs.size(); ++i) {
    finish(i, RunJob(suite, jobs[i], options));
  }

  EvaluationResult result;
  result.suite = suite;
  // Back in the suite's order: by group, then frame.
  std::vector<size_t> order(jobs.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return std::make_pair(jobs[a].group, jobs[a].frame) <
           std::make_pair(jobs[b].group, jobs[b].frame);
  });
  for (size_t i : order) {
    for (FrameRecord& r : done[i]) result.records.push_back(std::move(r));
  }
  result.summaries = Summarise(suite, result.records);
  result.wall_s = MsSince(start) / 1000.0;
  return result;
}

}  // namespace pallet
