// The evaluation's outputs: per-frame CSV and JSON lines, the summary in Markdown and JSON.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "../core/json_writer.h"
#include "../core/text.h"
#include "eval_internal.h"
#include "pallet/core/error.h"
#include "pallet/eval/evaluation.h"

namespace pallet {
namespace {

namespace fs = std::filesystem;
using internal::IsAccuracyRecord;

std::string Percent(double share) { return Fixed(100.0 * share, 1) + "%"; }

std::string CsvQuote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary);
  file << text;
  file.close();
  if (!file) throw InputError(path.string() + ": cannot write");
}

// The stage names of every record, in the order they first appear.
std::vector<std::string> StageNames(const std::vector<EvaluationResult>& results) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      for (const auto& stage : r.stages.stages_ms) {
        if (seen.insert(stage.first).second) names.push_back(stage.first);
      }
    }
  }
  return names;
}

std::string Csv(const std::vector<EvaluationResult>& results) {
  const std::vector<std::string> stages = StageNames(results);
  std::ostringstream out;
  out << "suite,group,kind,side,variant,frame,scene,noise_seed,texture_seed,offset_x_mm,"
         "offset_y_mm,offset_z_mm,offset_yaw_deg,expected,status,correct,truth_x_mm,truth_y_mm,"
         "truth_z_mm,truth_yaw_deg,truth_pitch_deg,truth_roll_deg,estimate_x_mm,estimate_y_mm,"
         "estimate_z_mm,estimate_yaw_deg,estimate_pitch_deg,estimate_roll_deg,error_x_mm,"
         "error_y_mm,error_z_mm,error_yaw_deg,sigma_x_mm,sigma_y_mm,sigma_z_mm,sigma_yaw_deg,"
         "score,frame_read,render_ms,localize_ms,window_mean_grey,window_saturated_share";
  for (const std::string& s : stages) out << ",stage_" << s << "_ms";
  out << ",message\n";
  auto num = [](double v, int d) { return std::isfinite(v) ? Fixed(v, d) : std::string(); };
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      const SuiteGroup& g = result.suite.groups[r.group];
      out << result.suite.name << ',' << g.name << ',' << ToString(g.kind) << ','
          << ToString(g.side) << ',' << ToString(r.variant) << ',' << r.frame << ','
          << CsvQuote(r.scene) << ',' << r.noise_seed << ',' << r.texture_seed;
      for (int a = 0; a < 3; ++a) out << ',' << num(r.offset_mm[a], 3);
      out << ',' << num(r.offset_yaw_deg, 4) << ',' << r.ExpectedText() << ',' << r.status << ','
          << (r.Correct() ? 1 : 0);
      auto angles = [&](const YawPitchRoll& a) {
        out << ',' << num(a.yaw_deg, 5) << ',' << num(a.pitch_deg, 5) << ',' << num(a.roll_deg, 5);
      };
      if (r.truth_present) {
        for (int a = 0; a < 3; ++a) out << ',' << num(r.truth_mm[a], 4);
        angles(r.truth_angles);
      } else {
        out << ",,,,,,";
      }
      if (r.has_estimate) {
        for (int a = 0; a < 3; ++a) out << ',' << num(r.estimate_mm[a], 4);
        angles(r.estimate_angles);
      } else {
        out << ",,,,,,";
      }
      if (r.has_estimate && r.truth_present) {
        for (int a = 0; a < 3; ++a) out << ',' << num(r.ErrorMm()[a], 4);
        out << ',' << num(r.YawErrorDeg(), 5);
      } else {
        out << ",,,,";
      }
      if (r.has_estimate) {
        for (int a = 0; a < 3; ++a) out << ',' << num(r.sigma_mm[a], 4);
        out << ',' << num(r.sigma_yaw_deg, 5) << ',' << num(r.score, 3);
      } else {
        out << ",,,,,";
      }
      out << ',' << (r.frame_read ? 1 : 0) << ',' << num(r.render_ms, 1) << ','
          << num(r.localize_ms, 2) << ',' << num(r.window_mean_grey, 2) << ','
          << num(r.window_saturated_share, 4);
      for (const std::string& s : stages) {
        out << ',';
        for (const auto& stage : r.stages.stages_ms) {
          if (stage.first == s) out << num(stage.second, 3);
        }
      }
      out << ',' << CsvQuote(r.message) << '\n';
    }
  }
  return out.str();
}

void PoseJson(JsonWriter& json, const Eigen::Vector3d& mm, const YawPitchRoll& a) {
  json.Key("position_mm").Numbers({mm.x(), mm.y(), mm.z()});
  json.Key("yaw_deg").Value(a.yaw_deg).Key("pitch_deg").Value(a.pitch_deg);
  json.Key("roll_deg").Value(a.roll_deg);
}

std::string JsonLines(const std::vector<EvaluationResult>& results) {
  std::string out;
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      const SuiteGroup& g = result.suite.groups[r.group];
      JsonWriter json;
      json.BeginObject();
      json.Key("suite").Value(result.suite.name).Key("group").Value(g.name);
      json.Key("kind").Value(ToString(g.kind)).Key("side").Value(ToString(g.side));
      json.Key("variant").Value(ToString(r.variant)).Key("frame").Value(r.frame);
      json.Key("scene").Value(r.scene);
      json.Key("noise_seed").Value(static_cast<unsigned long long>(r.noise_seed));
      json.Key("texture_seed").Value(static_cast<unsigned long long>(r.texture_seed));
      json.Key("offset_mm").Numbers({r.offset_mm.x(), r.offset_mm.y(), r.offset_mm.z()});
      json.Key("offset_yaw_deg").Value(r.offset_yaw_deg);
      if (IsRackGroup(g.kind)) json.Key("offset_roll_deg").Value(r.offset_roll_deg);
      json.Key("expected").Value(r.ExpectedText()).Key("status").Value(r.status);
      json.Key("correct").Value(r.Correct()).Key("message").Value(r.message);
      json.Key("truth");
      if (r.truth_present) {
        json.BeginObject();
        PoseJson(json, r.truth_mm, r.truth_angles);
        json.EndObject();
      } else {
        json.Null();
      }
      json.Key("estimate");
      if (r.has_estimate) {
        json.BeginObject();
        PoseJson(json, r.estimate_mm, r.estimate_angles);
        json.Key("sigma_mm").Numbers({r.sigma_mm.x(), r.sigma_mm.y(), r.sigma_mm.z()});
        json.Key("sigma_yaw_deg").Value(r.sigma_yaw_deg).Key("score").Value(r.score);
        json.EndObject();
      } else {
        json.Null();
      }
      json.Key("error");
      if (r.has_estimate && r.truth_present) {
        const Eigen::Vector3d e = r.ErrorMm();
        json.BeginObject().Key("position_mm").Numbers({e.x(), e.y(), e.z()});
        json.Key("yaw_deg").Value(r.YawErrorDeg()).EndObject();
      } else {
        json.Null();
      }
      json.Key("frame_read").Value(r.frame_read).Key("render_ms").Value(r.render_ms);
      json.Key("localize_ms").Value(r.localize_ms);
      json.Key("window_mean_grey");
      if (std::isfinite(r.window_mean_grey)) {
        json.Value(r.window_mean_grey);
      } else {
        json.Null();
      }
      json.Key("window_saturated_share");
      if (std::isfinite(r.window_saturated_share)) {
        json.Value(r.window_saturated_share);
      } else {
        json.Null();
      }
      if (g.kind == GroupKind::kVolume) {
        json.Key("volume_seen_share").Value(r.volume_seen_share);  // null when not checked
        json.Key("volume_object_mm").Value(r.volume_object_mm);
      }
      if (g.kind == GroupKind::kVolume || g.kind == GroupKind::kBeam) {
        json.Key("hint_factor").Value(r.hint_factor);
        if (!r.after_hint_status.empty()) {
          json.Key("after_hint_status").Value(r.after_hint_status);
          json.Key("after_hint_message").Value(r.after_hint_message);
        }
      }
      json.Key("stages_ms").BeginObject();
      for (const auto& [stage, ms] : r.stages.stages_ms) json.Key(stage).Value(ms);
      json.EndObject().EndObject();
      out += json.str() + "\n";
    }
  }
  return out;
}

void AxisJson(JsonWriter& json, const char* key, const AxisStats& s) {
  json.Key(key).BeginObject().Key("count").Value(s.count);
  json.Key("rms").Numbers({s.rms.begin(), s.rms.end()});
  json.Key("mean").Numbers({s.mean.begin(), s.mean.end()});
  json.Key("worst").Numbers({s.worst.begin(), s.worst.end()});
  json.Key("std_dev").Numbers({s.std_dev.begin(), s.std_dev.end()});
  json.EndObject();
}

std::string SummaryJson(const std::vector<EvaluationResult>& results, const ReportContext& c) {
  JsonWriter json;
  json.BeginObject().Key("command").Value(c.command).Key("machine").Value(c.machine);
  json.Key("jobs").Value(c.jobs).Key("suites").BeginArray();
  for (const EvaluationResult& result : results) {
    json.BeginObject().Key("name").Value(result.suite.name);
    json.Key("file").Value(result.suite.source_path).Key("wall_s").Value(result.wall_s);
    json.Key("requirements_met").Value(result.RequirementsMet()).Key("groups").BeginArray();
    for (const GroupSummary& s : result.summaries) {
      const SuiteGroup& g = result.suite.groups[s.group];
      json.BeginObject().Key("group").Value(g.name).Key("kind").Value(ToString(g.kind));
      json.Key("side").Value(ToString(g.side)).Key("variant").Value(ToString(s.variant));
      json.Key("frames").Value(s.frames).Key("correct").Value(s.correct);
      json.Key("found").Value(s.found).Key("false_found").Value(s.false_found);
      if (g.kind == GroupKind::kVolume) json.Key("false_free").Value(s.false_free);
      if (s.hinted > 0) {
        json.Key("hinted").Value(s.hinted);
        json.Key("correct_following_hint").Value(s.correct_following_hint);
        if (g.kind == GroupKind::kVolume) {
          json.Key("false_free_following_hint").Value(s.false_free_following_hint);
        }
      }
      json.Key("errors").Value(s.errors).Key("statuses").BeginObject();
      for (const auto& [status, n] : s.status_counts) json.Key(status).Value(n);
      json.EndObject();
      AxisJson(json, "accuracy", s.accuracy);
      json.Key("within_sigma").Numbers({s.within_sigma.begin(), s.within_sigma.end()});
      if (g.kind == GroupKind::kPlacement) AxisJson(json, "change", s.change);
      json.Key("median_ms").Value(s.median_ms).Key("p90_ms").Value(s.p90_ms);
      json.Key("stage_median_ms").BeginObject();
      for (const auto& [stage, ms] : s.stage_median_ms) json.Key(stage).Value(ms);
      json.EndObject().Key("failed_requirements").BeginArray();
      for (const std::string& f : s.failed_requirements) json.Value(f);
      json.EndArray().EndObject();
    }
    json.EndArray().EndObject();
  }
  json.EndArray().EndObject();
  return json.str() + "\n";
}

// Pooled over the results: the largest RMS of the three position axes, and the yaw RMS, of the
// found frames of one side's detection and placement groups (full variant).
struct Headline {
  int frames = 0, correct = 0, found = 0;
  int negatives = 0, false_found = 0;
  double rms_mm[3] = {0, 0, 0};
  double rms_yaw_deg = 0;
  int accuracy_count = 0;
  double repeat_std_mm = NAN;
  double change_rms_mm = NAN;
  double median_ms = NAN;
};

Headline SideHeadline(const std::vector<EvaluationResult>& results, PalletSide side) {
  Headline h;
  double sum2[4] = {0, 0, 0, 0};
  std::vector<double> change_rms, repeat_std, timing;
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      const SuiteGroup& g = result.suite.groups[r.group];
      if (g.side != side || r.variant != Variant::kFull) continue;
      if (g.kind == GroupKind::kDetection) {
        ++h.frames;
        h.correct += r.Correct();
        if (r.expected == Status::kFound) h.found += r.Found();
        if (r.expected != Status::kFound) {
          ++h.negatives;
          h.false_found += r.Found();
        }
      }
      if (IsAccuracyRecord(r) && r.expected == Status::kFound &&
          (g.kind == GroupKind::kDetection || g.kind == GroupKind::kPlacement)) {
        const Eigen::Vector3d e = r.ErrorMm();
        for (int a = 0; a < 3; ++a) sum2[a] += e[a] * e[a];
        sum2[3] += r.YawErrorDeg() * r.YawErrorDeg();
        ++h.accuracy_count;
      }
    }
    for (const GroupSummary& s : result.summaries) {
      const SuiteGroup& g = result.suite.groups[s.group];
      if (g.side != side || s.variant != Variant::kFull) continue;
      if (g.kind == GroupKind::kRepeatability && s.accuracy.count > 1) {
        repeat_std.push_back(
            std::max({s.accuracy.std_dev[0], s.accuracy.std_dev[1], s.accuracy.std_dev[2]}));
      }
      if (g.kind == GroupKind::kPlacement && s.change.count > 0) {
        change_rms.push_back(std::max({s.change.rms[0], s.change.rms[1], s.change.rms[2]}));
      }
      if (g.kind == GroupKind::kTiming) timing.push_back(s.median_ms);
    }
  }
  if (h.accuracy_count > 0) {
    for (int a = 0; a < 3; ++a) h.rms_mm[a] = std::sqrt(sum2[a] / h.accuracy_count);
    h.rms_yaw_deg = std::sqrt(sum2[3] / h.accuracy_count);
  }
  if (!repeat_std.empty())
    h.repeat_std_mm = *std::max_element(repeat_std.begin(), repeat_std.end());
  if (!change_rms.empty())
    h.change_rms_mm = *std::max_element(change_rms.begin(), change_rms.end());
  if (!timing.empty()) h.median_ms = *std::max_element(timing.begin(), timing.end());
  return h;
}

bool HasSide(const std::vector<EvaluationResult>& results, PalletSide side) {
  for (const EvaluationResult& result : results) {
    for (const SuiteGroup& g : result.suite.groups) {
      if (g.side == side) return true;
    }
  }
  return false;
}

void HeadlineTable(const std::vector<EvaluationResult>& results, std::ostringstream& md) {
  std::vector<PalletSide> sides;
  for (PalletSide side : {PalletSide::kShort, PalletSide::kLong}) {
    if (HasSide(results, side)) sides.push_back(side);
  }
  std::vector<Headline> h;
  for (PalletSide side : sides) h.push_back(SideHeadline(results, side));
  md << "| | ";
  for (PalletSide side : sides) md << "this localizer, " << ToString(side) << " side | ";
  md << "thesis (SPEC §6) | published stereo systems |\n|---|";
  for (size_t i = 0; i < sides.size(); ++i) md << "---|";
  md << "---|---|\n";
  auto row = [&](const std::string& name, auto cell, const std::string& thesis,
                 const std::string& published) {
    md << "| " << name << " | ";
    for (const Headline& x : h) md << cell(x) << " | ";
    md << thesis << " | " << published << " |\n";
  };
  row(
      "position error, RMS x / y / z (found frames of detection and placement groups)",
      [](const Headline& x) {
        return x.accuracy_count ? Fixed(x.rms_mm[0], 3) + " / " + Fixed(x.rms_mm[1], 3) + " / " +
                                      Fixed(x.rms_mm[2], 3) + " mm (" +
                                      std::to_string(x.accuracy_count) + " frames)"
                                : std::string("-");
      },
      "\"greater than 5 mm precision\" on limited data", "about 1 cm");
  row(
      "yaw error, RMS",
      [](const Headline& x) {
        return x.accuracy_count ? Fixed(x.rms_yaw_deg, 4) + " deg" : std::string("-");
      },
      "-", "about 1 deg");
  row(
      "pallets found (detection groups expecting found)",
      [](const Headline& x) {
        const int expected = x.frames - x.negatives;
        return expected ? std::to_string(x.found) + " of " + std::to_string(expected)
                        : std::string("-");
      },
      "-", "-");
  row(
      "found on scenes without a usable pallet",
      [](const Headline& x) {
        return x.negatives ? std::to_string(x.false_found) + " of " + std::to_string(x.negatives)
                           : std::string("-");
      },
      "-", "-");
  row(
      "repeatability, largest standard deviation of an axis",
      [](const Headline& x) { return Fixed(x.repeat_std_mm, 3) + " mm"; }, "-", "-");
  row(
      "placement, largest RMS error of the estimated change",
      [](const Headline& x) { return Fixed(x.change_rms_mm, 3) + " mm"; }, "-", "-");
  row(
      "Localize, median (timing groups)",
      [](const Headline& x) { return Fixed(x.median_ms, 1) + " ms"; }, "-", "-");
}

std::string Cell3(const std::array<double, 4>& v, int decimals) {
  return Fixed(v[0], decimals) + " / " + Fixed(v[1], decimals) + " / " + Fixed(v[2], decimals);
}

// The beam and volume groups as a camera that follows the camera hint gives them (`pallet eval
// --follow-hint`): a hinted frame taken again at the hinted exposure counts by that take.
void HintTable(const EvaluationResult& result, std::ostringstream& md) {
  bool any = false;
  for (const GroupSummary& s : result.summaries) any = any || s.hinted > 0;
  if (!any) return;
  md << "\nFollowing the camera hint (each hinted frame taken again at the hinted exposure):\n\n"
        "| group | frames | with a hint | as expected: first frame | as expected: following "
        "the hint | free that are not: following the hint |\n|---|---|---|---|---|---|\n";
  for (const GroupSummary& s : result.summaries) {
    const SuiteGroup& g = result.suite.groups[s.group];
    if (g.kind != GroupKind::kBeam && g.kind != GroupKind::kVolume) continue;
    md << "| " << g.name << " | " << s.frames << " | " << s.hinted << " | " << s.correct << " | "
       << s.correct_following_hint << " | "
       << (g.kind == GroupKind::kVolume ? std::to_string(s.false_free_following_hint) : "-")
       << " |\n";
  }
}

void GroupTable(const EvaluationResult& result, std::ostringstream& md) {
  // Beam groups: found is the beam found, the errors are the edge's (x is 0 by construction);
  // volume groups: "false found" counts the frames called free that are not.
  md << "| group | kind | side | variant | frames | as expected | found | false found (free) | "
        "errors | RMS x / y / z mm | worst x / y / z mm | yaw RMS deg | within 1 / 2 / 3 sigma | "
        "std x / y / z mm | change RMS x / y / z mm | median / p90 ms |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const GroupSummary& s : result.summaries) {
    const SuiteGroup& g = result.suite.groups[s.group];
    const bool acc = s.accuracy.count > 0;
    md << "| " << g.name << " | " << ToString(g.kind) << " | " << ToString(g.side) << " | "
       << ToString(s.variant) << " | " << s.frames << " | " << s.correct << " | " << s.found
       << " | "
       << (g.kind == GroupKind::kVolume ? std::to_string(s.false_free) + " free"
                                        : std::to_string(s.false_found))
       << " | " << s.errors << " | " << (acc ? Cell3(s.accuracy.rms, 3) : "-") << " | "
       << (acc ? Cell3(s.accuracy.worst, 3) : "-") << " | "
       << (acc ? Fixed(s.accuracy.rms[3], 4) : "-") << " | "
       << (acc ? Percent(s.within_sigma[0]) + " / " + Percent(s.within_sigma[1]) + " / " +
                     Percent(s.within_sigma[2])
               : "-")
       << " | "
       << (g.kind == GroupKind::kRepeatability && s.accuracy.count > 1
               ? Cell3(s.accuracy.std_dev, 3)
               : "-")
       << " | "
       << (g.kind == GroupKind::kPlacement && s.change.count > 0 ? Cell3(s.change.rms, 3) : "-")
       << " | " << Fixed(s.median_ms, 1) << " / " << Fixed(s.p90_ms, 1) << " |\n";
  }
}

// Detection by the frame's exposure, for the detection groups that expect a pallet (full
// variant): the window's mean grey under kDimGrey (darker than issue 15's dimmest frame), up to
// kUsableGrey (the localizer's default min_mean_grey: found, with a camera hint), above it, and
// more than kBrightShare saturated (brighter than the issue's brightest frame).
void ExposureTable(const EvaluationResult& result, std::ostringstream& md) {
  constexpr double kDimGrey = 8.0, kUsableGrey = 16.0, kBrightShare = 0.10;
  struct Cells {
    std::array<int, 5> frames{}, found{};  // dim, usable-dim, lit, bright, unknown
  };
  std::vector<std::pair<int, Cells>> rows;
  for (const FrameRecord& r : result.records) {
    const SuiteGroup& g = result.suite.groups[r.group];
    if (g.kind != GroupKind::kDetection || r.expected != Status::kFound ||
        r.variant != Variant::kFull) {
      continue;
    }
    auto it =
        std::find_if(rows.begin(), rows.end(), [&](const auto& x) { return x.first == r.group; });
    if (it == rows.end()) it = rows.insert(rows.end(), {r.group, Cells()});
    int bin = 4;
    if (std::isfinite(r.window_mean_grey)) {
      bin = r.window_saturated_share > kBrightShare ? 3
            : r.window_mean_grey < kDimGrey         ? 0
            : r.window_mean_grey < kUsableGrey      ? 1
                                                    : 2;
    }
    ++it->second.frames[bin];
    it->second.found[bin] += r.Found() ? 1 : 0;
  }
  if (rows.empty()) return;
  md << "\nFound by the search window's exposure (full variant; mean grey of the left image in "
        "the window, 8-bit scale):\n\n| group | mean grey < "
     << Fixed(kDimGrey, 0) << " | " << Fixed(kDimGrey, 0) << "-" << Fixed(kUsableGrey, 0) << " | "
     << Fixed(kUsableGrey, 0) << " and more | over " << Percent(kBrightShare)
     << " saturated | no window |\n|---|---|---|---|---|---|\n";
  for (const auto& [group, cells] : rows) {
    md << "| " << result.suite.groups[group].name << " |";
    for (int b = 0; b < 5; ++b) {
      md << " " << cells.found[b] << " of " << cells.frames[b] << " |";
    }
    md << "\n";
  }
}

void StageTable(const EvaluationResult& result, std::ostringstream& md) {
  bool any = false;
  for (const GroupSummary& s : result.summaries) {
    const SuiteGroup& g = result.suite.groups[s.group];
    if (g.kind != GroupKind::kTiming) continue;
    if (!any) {
      md << "\nStage timings (median over the timing groups' frames, each the median of "
            "its repeats):\n\n| group | variant | stage medians (ms) |\n|---|---|---|\n";
      any = true;
    }
    md << "| " << g.name << " | " << ToString(s.variant) << " | ";
    for (const auto& [stage, ms] : s.stage_median_ms) md << stage << " " << Fixed(ms, 2) << "; ";
    md << "total " << Fixed(s.median_ms, 2) << " |\n";
  }
}

// Each stage's worth: the same groups' RMS errors with every variant side by side.
void AblationTable(const EvaluationResult& result, std::ostringstream& md) {
  if (result.suite.variants.size() < 2) return;
  md << "\nAblation (RMS x / y / z mm, yaw deg, of each variant's poses; a variant's pose counts "
        "whatever its status):\n\n| group |";
  for (Variant v : result.suite.variants) md << " " << ToString(v) << " |";
  md << "\n|---|";
  for (size_t i = 0; i < result.suite.variants.size(); ++i) md << "---|";
  md << "\n";
  for (size_t g = 0; g < result.suite.groups.size(); ++g) {
    std::ostringstream row;
    bool any = false;
    row << "| " << result.suite.groups[g].name << " |";
    for (Variant v : result.suite.variants) {
      for (const GroupSummary& s : result.summaries) {
        if (s.group != static_cast<int>(g) || s.variant != v) continue;
        if (s.accuracy.count == 0) {
          row << " - |";
          continue;
        }
        any = true;
        row << " " << Cell3(s.accuracy.rms, 3) << "; " << Fixed(s.accuracy.rms[3], 4) << " ("
            << s.accuracy.count << ") |";
      }
    }
    if (any) md << row.str() << "\n";
  }
}

void Unexpected(const EvaluationResult& result, std::ostringstream& md) {
  int shown = 0, total = 0;
  std::ostringstream lines;
  for (const FrameRecord& r : result.records) {
    if (r.variant != Variant::kFull || r.Correct()) continue;
    ++total;
    if (shown++ >= 40) continue;
    const SuiteGroup& g = result.suite.groups[r.group];
    lines << "- " << g.name << " #" << r.frame << " (" << r.scene << ", offset "
          << Fixed(r.offset_mm.x(), 1) << ", " << Fixed(r.offset_mm.y(), 1) << ", "
          << Fixed(r.offset_mm.z(), 1) << " mm, yaw " << Fixed(r.offset_yaw_deg, 2)
          << " deg): expected " << r.ExpectedText() << ", got " << r.status << ": " << r.message
          << "\n";
  }
  md << "\nFrames not as expected (full variant): " << total << "\n";
  if (total) md << "\n" << lines.str();
  if (total > 40) md << "- ... and " << total - 40 << " more (frames.csv has them all)\n";
}

}  // namespace

std::string SummaryMarkdown(const std::vector<EvaluationResult>& results,
                            const ReportContext& context) {
  std::ostringstream md;
  int frames = 0;
  double wall_s = 0;
  for (const EvaluationResult& r : results) {
    frames += static_cast<int>(r.records.size());
    wall_s += r.wall_s;
  }
  md << "## Evaluation\n\n";
  md << "Command: `" << context.command << "`  \n";
  md << "Machine: " << context.machine << "  \n";
  md << "Jobs: " << context.jobs << "; " << frames << " localisations; wall time "
     << Fixed(wall_s, 1) << " s.\n\n";
  md << "Errors are estimate minus truth of the pallet origin in the camera frame (x right, y "
        "down, z forward), on rendered frames with sensor noise (SPEC §6).\n\n";
  HeadlineTable(results, md);
  for (const EvaluationResult& result : results) {
    md << "\n### Suite " << result.suite.name << " (" << result.suite.source_path << ")\n\n";
    if (!result.suite.description.empty()) md << result.suite.description << "\n\n";
    GroupTable(result, md);
    HintTable(result, md);
    ExposureTable(result, md);
    AblationTable(result, md);
    StageTable(result, md);
    Unexpected(result, md);
    md << "\nRequirements: ";
    bool all = true;
    for (const GroupSummary& s : result.summaries) {
      for (const std::string& f : s.failed_requirements) {
        md << "\n- FAILED " << result.suite.groups[s.group].name << ": " << f;
        all = false;
      }
    }
    md << (all ? "all met.\n" : "\n");
  }
  return md.str();
}

void WriteEvaluation(const std::vector<EvaluationResult>& results, const ReportContext& context,
                     const std::string& directory) {
  std::error_code error;
  fs::create_directories(fs::path(directory) / "plots", error);
  if (error) throw InputError(directory + ": cannot create the output folder: " + error.message());
  WriteFile(fs::path(directory) / "frames.csv", Csv(results));
  WriteFile(fs::path(directory) / "frames.jsonl", JsonLines(results));
  WriteFile(fs::path(directory) / "summary.json", SummaryJson(results, context));
  const std::vector<std::string> plots =
      internal::WriteEvaluationPlots(results, (fs::path(directory) / "plots").string());
  std::string md = SummaryMarkdown(results, context);
  md += "\nPlots: ";
  for (size_t i = 0; i < plots.size(); ++i) md += (i ? ", " : "") + ("plots/" + plots[i]);
  md += "\n";
  WriteFile(fs::path(directory) / "summary.md", md);
}

}  // namespace pallet
