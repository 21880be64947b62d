// pallet eval SUITE.yaml [SUITE.yaml ...] --out DIR [--jobs N] [--variants LIST]
#include <sys/utsname.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "args.h"
#include "commands.h"
#include "pallet/eval/evaluation.h"
#include "pallet/eval/suite.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet eval SUITE.yaml [SUITE.yaml ...] --out DIR [--jobs N]\n"
    "                   [--variants full,coarse_only,no_subpixel] [--frames-dir DIR]\n"
    "                   [--follow-hint] [--list]\n"
    "  renders every frame of the suites, localises each with every variant, compares with\n"
    "  the ground truth, and writes DIR/frames.csv, frames.jsonl, summary.md, summary.json and\n"
    "  plots/*.png\n"
    "  --jobs      frames rendered and localised at once (default 1; timing groups run alone)\n"
    "  --variants  replaces the suites' variants: full (the product), coarse_only (no Ceres\n"
    "              refinement), no_subpixel (no sub-pixel disparity refinement)\n"
    "  --frames-dir  keeps every frame there (left/right/rig/truth, as `pallet render` writes\n"
    "              them) and reads it back instead of rendering when it is there from a run of\n"
    "              the same suite, group, scene, seeds and placement\n"
    "  --follow-hint  beam and volume groups: a frame whose result has a camera hint is taken\n"
    "              again at the hinted exposure (rendered again) and checked again; the report\n"
    "              gives the groups both ways\n"
    "  --list      reads the suites and prints their groups and frame counts, renders nothing\n"
    "exit status: 0 every group's requirements met, 3 a requirement not met, 1 bad input\n"
    "  (a suite or scene file: the message names the file and the key), 2 usage\n";

constexpr int kExitRequirementsNotMet = 3;

struct EvalArgs {
  std::vector<std::string> suites;
  std::string out;
  int jobs = 1;
  std::vector<Variant> variants;  // empty: the suites' own
  bool list = false;
  bool follow_hint = false;
  std::string frames_dir;
  std::string command;
};

EvalArgs ParseArgs(const Args& args) {
  const ArgParser parser(args, {"out", "jobs", "variants", "frames-dir"}, {"list", "follow-hint"});
  EvalArgs parsed;
  parsed.suites = parser.Positional();
  if (parsed.suites.empty()) throw UsageError("give at least one suite file");
  parsed.list = parser.Has("list");
  parsed.follow_hint = parser.Has("follow-hint");
  if (!parsed.list) parsed.out = parser.Get("out");
  parsed.jobs = parser.GetInt("jobs", 1);
  parsed.frames_dir = parser.Get("frames-dir", "");
  if (parsed.jobs < 1 || parsed.jobs > 64) throw UsageError("--jobs must be in [1, 64]");
  if (parser.Has("variants")) {
    std::stringstream list(parser.Get("variants"));
    std::string name;
    while (std::getline(list, name, ',')) {
      bool known = false;
      for (Variant v : {Variant::kFull, Variant::kCoarseOnly, Variant::kNoSubpixel}) {
        if (name == ToString(v)) {
          parsed.variants.push_back(v);
          known = true;
        }
      }
      if (!known) {
        throw UsageError("unknown variant '" + name + "' (known: full, coarse_only, no_subpixel)");
      }
    }
    if (parsed.variants.empty()) throw UsageError("--variants needs at least one variant");
  }
  parsed.command = "pallet eval";
  for (const std::string& a : args) parsed.command += " " + a;
  return parsed;
}

std::string MachineDescription() {
  std::string cpu = "unknown CPU";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  struct utsname name;
  std::string system = "unknown system";
  if (uname(&name) == 0) system = std::string(name.sysname) + " " + name.release;
  return cpu + ", " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads, " +
         system;
}

// A bar on a terminal; on anything else a plain line now and then.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(std::string suite) : suite_(std::move(suite)), tty_(isatty(2)) {}

  void operator()(const EvaluationProgress& p) {
    const double left_s = p.done ? p.elapsed_s / p.done * (p.total - p.done) : 0.0;
    if (tty_) {
      const int width = 30, filled = p.total ? width * p.done / p.total : width;
      std::fprintf(stderr, "\r%s [%s%s] %d/%d frames, %.0f s left  ", suite_.c_str(),
                   std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(),
                   p.done, p.total, left_s);
      if (p.done == p.total) std::fprintf(stderr, "\n");
    } else if (p.done == p.total || p.elapsed_s - last_s_ >= 10.0 || p.done == 1) {
      std::fprintf(stderr, "%s: %d/%d frames, %.0f s elapsed, %.0f s left\n", suite_.c_str(),
                   p.done, p.total, p.elapsed_s, left_s);
      last_s_ = p.elapsed_s;
    }
  }

 private:
  std::string suite_;
  bool tty_;
  double last_s_ = 0.0;
};

int Run(const EvalArgs& args) {
  std::vector<Suite> suites;
  for (const std::string& path : args.suites) {
    suites.push_back(LoadSuite(path));
    if (!args.variants.empty()) suites.back().variants = args.variants;
  }
  if (args.list) {
    for (const Suite& suite : suites) {
      std::printf("%s (%s): %d frames, variants", suite.name.c_str(), suite.source_path.c_str(),
                  CountFrames(suite));
      for (Variant v : suite.variants) std::printf(" %s", ToString(v));
      std::printf("\n");
      for (const SuiteGroup& g : suite.groups) {
        Suite one = suite;
        one.groups = {g};
        std::printf("  %-26s %-13s %-5s %3zu scenes %4d frames, expect %s\n", g.name.c_str(),
                    ToString(g.kind), ToString(g.side), g.scenes.size(), CountFrames(one),
                    ExpectedText(g).c_str());
      }
    }
    return 0;
  }
  EvaluationOptions options;
  options.jobs = args.jobs;
  options.frames_directory = args.frames_dir;
  options.follow_hint = args.follow_hint;
  std::vector<EvaluationResult> results;
  for (const Suite& suite : suites) {
    ProgressPrinter printer(suite.name);
    results.push_back(RunSuite(suite, options, std::ref(printer)));
  }
  ReportContext context;
  context.command = args.command;
  context.machine = MachineDescription();
  context.jobs = args.jobs;
  WriteEvaluation(results, context, args.out);
  bool met = true;
  for (const EvaluationResult& result : results) {
    for (const GroupSummary& s : result.summaries) {
      const SuiteGroup& g = result.suite.groups[s.group];
      if (s.variant != Variant::kFull && result.suite.variants.size() > 1) continue;
      std::printf("%s/%s (%s): %d frames, %d as expected (%s)", result.suite.name.c_str(),
                  g.name.c_str(), ToString(s.variant), s.frames, s.correct,
                  ExpectedText(g).c_str());
      if (g.kind == GroupKind::kVolume) std::printf(", %d free that are not", s.false_free);
      if (s.hinted > 0) {
        std::printf(" (following the hint on %d: %d as expected", s.hinted,
                    s.correct_following_hint);
        if (g.kind == GroupKind::kVolume) {
          std::printf(", %d free that are not", s.false_free_following_hint);
        }
        std::printf(")");
      }
      if (s.accuracy.count > 0) {
        std::printf(", RMS %.3f / %.3f / %.3f mm, yaw %.4f deg", s.accuracy.rms[0],
                    s.accuracy.rms[1], s.accuracy.rms[2], s.accuracy.rms[3]);
      }
      if (g.kind == GroupKind::kRepeatability && s.accuracy.count > 1) {
        std::printf(", std %.3f / %.3f / %.3f mm", s.accuracy.std_dev[0], s.accuracy.std_dev[1],
                    s.accuracy.std_dev[2]);
      }
      if (s.change.count > 0) {
        std::printf(", change RMS %.3f / %.3f / %.3f mm", s.change.rms[0], s.change.rms[1],
                    s.change.rms[2]);
      }
      std::printf(", %s median %.1f ms\n",
                  g.kind == GroupKind::kBeam     ? "Locate"
                  : g.kind == GroupKind::kVolume ? "CheckOnBeam"
                                                 : "Localize",
                  s.median_ms);
      for (const std::string& f : s.failed_requirements) {
        std::printf("  requirement not met: %s\n", f.c_str());
        met = false;
      }
    }
  }
  std::printf("wrote %s/summary.md (frames.csv, frames.jsonl, summary.json, plots/)\n",
              args.out.c_str());
  return met ? 0 : kExitRequirementsNotMet;
}

}  // namespace

int RunEval(const Args& args) {
  return RunSubcommand<EvalArgs>("eval", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
