// pallet locate --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence DIR|VIDEO)
//               [--side short|long] [--expect-mm X,Y,Z] [--truck-from-camera FILE]
//               [--config FILE.yaml] [--json OUT] [--overlay OUT.png]
#include <algorithm>
#include <atomic>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "../core/json_writer.h"
#include "../core/statistics.h"
#include "../core/steady_clock.h"
#include "args.h"
#include "commands.h"
#include "frame_input.h"
#include "frame_sequence.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/live/capture.h"
#include "pallet/locate/config.h"
#include "pallet/locate/localizer.h"
#include "pallet/locate/pose_filter.h"
#include "pallet/locate/report.h"

namespace pallet::apps {
namespace {

namespace fs = std::filesystem;

const char kUsage[] =
    "usage: pallet locate --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence PATH |\n"
    "                     --video FILE [--realtime] | --camera N|/dev/videoN\n"
    "                     [--camera-mode hd720|hd1080] [--fps F])\n"
    "                     [--side short|long] [--expect-mm X,Y,Z] [--truck-from-camera FILE]\n"
    "                     [--config FILE.yaml] [--json OUT] [--overlay OUT.png]\n"
    "  finds the EUR pallet in one stereo frame and prints its pose and pockets\n"
    "  --rig        the rig the images come from (raw images for a raw rig)\n"
    "  --left/--right  the two images, or --sbs one side-by-side frame (left half, right half)\n"
    "  --sequence   a folder of frames (pairs named *left*/*right*, or side-by-side images) or a\n"
    "               video of side-by-side frames: one JSON line per frame, to --json or stdout,\n"
    "               with `filtered`: the poses of the frames so far fused (a truck standing\n"
    "               still; restarted when the pose jumps or a frame shows no pallet)\n"
    "  --video      a recorded side-by-side video through the camera's path: frames captured on\n"
    "               their own thread into a queue; with --realtime released at the video's frame\n"
    "               rate as a camera would (the newest frame wins, dropped frames are counted)\n"
    "  --camera     a live side-by-side stereo camera (a ZED) through V4L2, in --camera-mode\n"
    "               hd720 (2560x720, default 60 Hz) or hd1080 (3840x1080, 30 Hz); Ctrl-C stops\n"
    "               it. --video and --camera lines carry `capture` (frame index, arrival time,\n"
    "               latency from arrival to the line, dropped so far); the last line is\n"
    "               {\"summary\": ...} (frames, statuses, dropped, latency median, p99, max)\n"
    "  --side       the pallet side expected (default short)\n"
    "  --expect-mm  the expected centre of the face in the camera frame, millimetres\n"
    "               (default 0,0,<nominal distance of the side>)\n"
    "  --truck-from-camera  a YAML/JSON file with the 4x4 truck_from_camera (metres): adds the\n"
    "               fork adjustment (x forward, y left, z up)\n"
    "  --config     a YAML file setting options of the localizer and the filter by name (start\n"
    "               from `pallet config --defaults`); the JSON records it under `config`\n"
    "  --json       writes the result as JSON; --overlay writes the overlay picture\n"
    "exit status: 0 found, 3 a frame without a usable pallet (no_pallet, pocket_blocked,\n"
    "  outside_envelope, low_confidence), 1 bad input, 2 usage; a sequence exits 0 once it has\n"
    "  been read to the end, whatever its frames gave (1 when a video ends before the frames\n"
    "  its header announced, or a camera stops giving frames)\n";

constexpr int kExitNotFound = 3;

struct LocateArgs {
  StereoInputPaths input;
  std::string sequence;       // a folder (a video file goes to `video`)
  std::string video;          // --video, or --sequence FILE
  bool realtime = false;      // --video at its frame rate
  std::string camera;         // --camera
  CameraOptions camera_mode;  // --camera-mode, --fps
  FrameExpectation frame;     // --side, --expect-mm
  std::string truck_path;
  std::string config_path;
  std::string json_path;
  std::string overlay_path;
};

LocateArgs ParseArgs(const Args& args) {
  const ArgParser parser(
      args,
      {"rig", "left", "right", "sbs", "sequence", "video", "camera", "camera-mode", "fps", "side",
       "expect-mm", "truck-from-camera", "config", "json", "overlay"},
      {"realtime"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  LocateArgs parsed;
  parsed.input.rig_path = parser.Get("rig");
  const bool pair = parser.Has("left") || parser.Has("right");
  const int sources = (pair ? 1 : 0) + (parser.Has("sbs") ? 1 : 0) +
                      (parser.Has("sequence") ? 1 : 0) + (parser.Has("video") ? 1 : 0) +
                      (parser.Has("camera") ? 1 : 0);
  if (sources == 0) {
    throw UsageError("give --left and --right, --sbs, --sequence, --video or --camera");
  }
  if (sources > 1) {
    throw UsageError("give one of --left/--right, --sbs, --sequence, --video and --camera");
  }
  if (pair) {
    if (!parser.Has("left") || !parser.Has("right")) {
      throw UsageError("--left and --right go together");
    }
    parsed.input.left_path = parser.Get("left");
    parsed.input.right_path = parser.Get("right");
  }
  parsed.input.sbs_path = parser.Get("sbs", "");
  parsed.sequence = parser.Get("sequence", "");
  std::error_code error;
  if (!parsed.sequence.empty() && fs::is_regular_file(parsed.sequence, error)) {
    parsed.video = parsed.sequence;  // a video file as a sequence: read as fast as it goes
    parsed.sequence.clear();
  }
  parsed.video = parser.Get("video", parsed.video);
  parsed.realtime = parser.Has("realtime");
  if (parsed.realtime && !parser.Has("video")) throw UsageError("--realtime goes with --video");
  parsed.camera = parser.Get("camera", "");
  const std::string mode = parser.Get("camera-mode", "hd720");
  if (mode == "hd720") {
    parsed.camera_mode.frame_size_px = {2560, 720};
    parsed.camera_mode.rate_hz = 60;
  } else if (mode == "hd1080") {
    parsed.camera_mode.frame_size_px = {3840, 1080};
    parsed.camera_mode.rate_hz = 30;
  } else {
    throw UsageError("--camera-mode must be hd720 or hd1080, got '" + mode + "'");
  }
  if (parser.Has("fps")) {
    const int fps = parser.GetInt("fps", 0);
    if (fps < 1 || fps > 120) throw UsageError("--fps must be between 1 and 120");
    parsed.camera_mode.rate_hz = fps;
  }
  if (parsed.camera.empty() && (parser.Has("camera-mode") || parser.Has("fps"))) {
    throw UsageError("--camera-mode and --fps go with --camera");
  }
  parsed.frame = ParseFrameExpectation(parser);
  parsed.truck_path = parser.Get("truck-from-camera", "");
  parsed.config_path = parser.Get("config", "");
  parsed.json_path = parser.Get("json", "");
  parsed.overlay_path = parser.Get("overlay", "");
  if ((!parsed.sequence.empty() || !parsed.video.empty() || !parsed.camera.empty()) &&
      !parsed.overlay_path.empty()) {
    throw UsageError("--overlay is for one frame, not a sequence, video or camera");
  }
  return parsed;
}

void PrintSummary(const LocalizeResult& r) {
  char line[512];
  std::printf("status: %s\n%s\n", ToString(r.status), r.message.c_str());
  if (r.camera_hint.present) std::printf("camera hint: %s\n", r.camera_hint.advice.c_str());
  for (const PalletEstimate& p : r.pallets) {
    const Eigen::Vector3d t = p.camera_from_pallet.translation() * 1e3;
    const Eigen::Vector3d off = p.offset_from_expected_m * 1e3;
    std::snprintf(line, sizeof(line),
                  "pallet (%s side): position %.2f, %.2f, %.2f mm (+-%.2f, %.2f, %.2f, 1 sigma)\n"
                  "  offset from expected %+.2f, %+.2f, %+.2f mm; yaw %+.3f deg (+-%.3f), pitch "
                  "%+.3f, roll %+.3f; score %.2f\n",
                  ToString(r.side), t.x(), t.y(), t.z(), p.sigma_position_m.x() * 1e3,
                  p.sigma_position_m.y() * 1e3, p.sigma_position_m.z() * 1e3, off.x(), off.y(),
                  off.z(), p.angles.yaw_deg, p.sigma_yaw_deg, p.angles.pitch_deg, p.angles.roll_deg,
                  p.score);
    std::fputs(line, stdout);
    for (int k = 0; k < 2; ++k) {
      const PocketEstimate& pocket = p.pockets[k];
      std::printf("  %s pocket: centre %.1f, %.1f, %.1f mm, %.1f x %.1f mm%s\n",
                  k == 0 ? "left " : "right", pocket.center_m.x() * 1e3, pocket.center_m.y() * 1e3,
                  pocket.center_m.z() * 1e3, pocket.width_m * 1e3, pocket.height_m * 1e3,
                  pocket.blocked ? ", BLOCKED" : "");
    }
    if (p.fork_adjustment) {
      const ForkAdjustment& f = *p.fork_adjustment;
      std::printf(
          "  fork adjustment: side shift %+.1f mm, lift %+.1f mm, travel %.1f mm, yaw %+.3f deg\n",
          f.side_shift_mm, f.lift_mm, f.travel_mm, f.yaw_deg);
    }
  }
  std::printf("timing:");
  for (const auto& [stage, ms] : r.timings.stages_ms) std::printf(" %s %.1f,", stage.c_str(), ms);
  std::printf(" total %.1f ms\n", r.timings.TotalMs());
}

// A bad_input result for a frame that could not even be read.
LocalizeResult BadFrame(const LocateArgs& args, const Eigen::Vector3d& expected,
                        const std::string& why) {
  LocalizeResult r;
  r.status = Status::kBadInput;
  r.message = why;
  r.side = args.frame.side;
  r.expected_face_center_m = expected;
  return r;
}

// The JSON lines of a sequence, a video or a camera: each frame's result with its source, the
// filtered pose and the configuration; the statuses counted.
class LineWriter {
 public:
  LineWriter(const LocateArgs& args, const LocateConfig& config)
      : filter_(config.pose_filter), config_json_(ConfigJson(config, args.config_path)) {
    if (!args.json_path.empty()) {
      file_.open(args.json_path);
      if (!file_) throw InputError(args.json_path + ": cannot write");
    }
    out_ = args.json_path.empty() ? &std::cout : &file_;
  }

  // The frame's line: its result, source, filtered pose and configuration (one JSON object).
  std::string Line(const LocalizeResult& r, const std::string& source) {
    std::string json = WithSource(LocalizeJson(r), index_++, source);
    json = WithKey(json, "filtered", FilteredPoseJson(filter_.Add(r)));
    ++counts_[ToString(r.status)];
    return WithKey(json, "config", config_json_);
  }
  void Write(const std::string& line) {
    *out_ << line << "\n";
    out_->flush();
  }
  void Emit(const LocalizeResult& r, const std::string& source) { Write(Line(r, source)); }

  int frames() const { return index_; }
  const std::map<std::string, int>& counts() const { return counts_; }
  void PrintCounts() const {
    std::cerr << "pallet locate: " << index_ << " frames:";
    for (const auto& [status, n] : counts_) std::cerr << " " << status << " " << n;
    std::cerr << "\n";
  }

 private:
  PoseFilter filter_;
  std::string config_json_;
  std::ofstream file_;
  std::ostream* out_ = nullptr;
  std::map<std::string, int> counts_;
  int index_ = 0;
};

int RunSequence(const LocateArgs& args, const StereoRig& rig, const Localizer& localizer,
                const LocateConfig& config, const Eigen::Vector3d& expected) {
  std::error_code error;
  if (!fs::is_directory(args.sequence, error)) {
    throw InputError(args.sequence + ": no such folder or video file");
  }
  LineWriter lines(args, config);
  const std::vector<SequenceFrame> frames = ListFolder(args.sequence);
  if (frames.empty()) throw InputError(args.sequence + ": no image files in the folder");
  for (const SequenceFrame& f : frames) {
    if (!f.orphan.empty()) {
      lines.Emit(BadFrame(args, expected, f.orphan), f.name);
      continue;
    }
    cv::Mat left, right;
    try {
      ReadStereoInput({f.left, f.right, f.sbs, args.input.rig_path}, rig, &left, &right);
    } catch (const InputError& e) {
      lines.Emit(BadFrame(args, expected, e.what()), f.name);
      continue;
    }
    lines.Emit(localizer.Localize(left, right, args.frame.side, expected), f.name);
  }
  lines.PrintCounts();
  return 0;
}

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void OnInterrupt(int) { g_interrupted = 1; }

std::string UtcText(std::chrono::system_clock::time_point t) {
  const auto since = t.time_since_epoch();
  const std::time_t seconds = std::chrono::duration_cast<std::chrono::seconds>(since).count();
  const long micros = static_cast<long>(
      std::chrono::duration_cast<std::chrono::microseconds>(since).count() % 1000000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[40];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%S", &utc);
  char full[64];
  std::snprintf(full, sizeof(full), "%s.%06ldZ", text, micros);
  return full;
}

// A video or a camera: frames captured on their own thread into a bounded queue, localised as
// they come; each line with its capture record, a summary line at the end.
int RunLive(const LocateArgs& args, const StereoRig& rig, const Localizer& localizer,
            const LocateConfig& config, const Eigen::Vector3d& expected,
            std::unique_ptr<FrameSource> source, FrameQueue::Policy policy) {
  LineWriter lines(args, config);
  const std::string name = source->name();
  // A live camera keeps at most two frames waiting (the newest wins); a recording read as fast
  // as it is processed waits for the localizer.
  auto queue = std::make_shared<FrameQueue>(policy == FrameQueue::Policy::kBlock ? 4 : 2, policy);
  g_interrupted = 0;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  CaptureThread capture(std::move(source), queue);
  std::vector<double> latencies_ms;
  std::string end = "end of input";
  bool failed = false;
  auto last_frame = SteadyClock::now();
  for (;;) {
    if (g_interrupted) {
      end = "interrupted";
      break;
    }
    CapturedFrame frame;
    const FrameQueue::PopStatus popped = queue->Pop(&frame, std::chrono::milliseconds(100));
    if (popped == FrameQueue::PopStatus::kTimeout) {
      if (MsSince(last_frame) > args.camera_mode.stall_timeout_ms) {
        char text[160];
        std::snprintf(text, sizeof(text),
                      "%s: no frame for %.1f s: the camera stopped giving "
                      "frames (unplugged?)",
                      name.c_str(), args.camera_mode.stall_timeout_ms / 1000.0);
        end = text;
        failed = true;
        lines.Emit(BadFrame(args, expected, end), name + "#end");
        break;
      }
      continue;
    }
    if (popped == FrameQueue::PopStatus::kClosed) {
      const std::string reason = capture.end_reason();
      if (!reason.empty()) {
        if (lines.frames() == 0) throw InputError(reason);
        end = reason;
        failed = true;
        lines.Emit(BadFrame(args, expected, reason), name + "#end");
      }
      break;
    }
    last_frame = SteadyClock::now();
    const std::string frame_name = name + "#" + std::to_string(frame.index);
    LocalizeResult result;
    cv::Mat left, right;
    try {
      SplitSideBySide(frame.image, &left, &right);
      if (left.size() != rig.image_size) {
        throw InputError("the frame is " + SizeText(frame.image.size()) + ", two views of " +
                         SizeText(left.size()) + ", but the rig is calibrated for " +
                         SizeText(rig.image_size) + " images");
      }
      result = localizer.Localize(left, right, args.frame.side, expected);
    } catch (const InputError& e) {
      result = BadFrame(args, expected, e.what());
    }
    std::string line = lines.Line(result, frame_name);
    const double latency_ms = MsSince(frame.arrival);
    latencies_ms.push_back(latency_ms);
    JsonWriter record;
    record.BeginObject()
        .Key("index")
        .Value(frame.index)
        .Key("arrival_utc")
        .Value(UtcText(frame.arrival_utc))
        .Key("latency_ms")
        .Value(latency_ms)
        .Key("dropped")
        .Value(queue->dropped())
        .Key("queue_depth")
        .Value(static_cast<int>(queue->depth()))
        .EndObject();
    lines.Write(WithKey(line, "capture", record.str()));
  }
  capture.Stop();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  JsonWriter summary;
  summary.BeginObject().Key("summary").BeginObject();
  summary.Key("source").Value(name);
  summary.Key("frames").Value(lines.frames());
  summary.Key("frames_read").Value(capture.frames_read());
  summary.Key("statuses").BeginObject();
  for (const auto& [status, n] : lines.counts()) summary.Key(status).Value(n);
  summary.EndObject();
  summary.Key("dropped").Value(queue->dropped());
  summary.Key("max_queue_depth").Value(static_cast<int>(queue->max_depth()));
  summary.Key("latency_ms").BeginObject();
  summary.Key("median").Value(Percentile(latencies_ms, 0.5));
  summary.Key("p99").Value(Percentile(latencies_ms, 0.99));
  summary.Key("max").Value(Percentile(latencies_ms, 1.0));
  summary.EndObject();
  summary.Key("end").Value(end);
  summary.EndObject().EndObject();
  lines.Write(summary.str());
  lines.PrintCounts();
  char text[200];
  std::snprintf(text, sizeof(text),
                "pallet locate: %s: %d frames read, %d dropped, latency median %.1f ms, p99 %.1f "
                "ms; %s\n",
                name.c_str(), capture.frames_read(), queue->dropped(),
                Percentile(latencies_ms, 0.5), Percentile(latencies_ms, 0.99), end.c_str());
  std::cerr << text;
  return failed ? 1 : 0;
}

int RunOnce(const LocateArgs& args);

// Every run writes its JSON when it has a --json path, bad input too (so an earlier result never
// stays there); an output that cannot be written is found before the work starts.
int Run(const LocateArgs& args) {
  CheckWritable(args.json_path, "JSON result");
  CheckWritable(args.overlay_path, "overlay picture");
  try {
    return RunOnce(args);
  } catch (const std::exception& e) {
    if (!args.json_path.empty() && args.sequence.empty() && args.video.empty() &&
        args.camera.empty()) {
      const Eigen::Vector3d expected =
          args.frame.has_expected ? args.frame.expected_m
                                  : DefaultExpectedFaceCenter(EnvelopeOptions(), args.frame.side);
      WriteText(args.json_path, LocalizeJson(BadFrame(args, expected, e.what()), nullptr) + "\n");
    }
    throw;
  }
}

int RunOnce(const LocateArgs& args) {
  const StereoRig rig = ReadStereoRig(args.input.rig_path);
  for (const std::string& warning : CheckRigUnits(rig).warnings) {
    std::cerr << "pallet locate: warning: " << warning << "\n";
  }
  // (Every pallet of a result then carries its fork adjustment.)
  std::optional<Pose> truck;
  if (!args.truck_path.empty()) truck = ReadTruckFromCamera(args.truck_path);
  const LocateConfig config =
      args.config_path.empty() ? LocateConfig() : ReadLocateConfig(args.config_path);
  LocalizerOptions options = config.localizer;
  options.truck_from_camera = truck;
  const Eigen::Vector3d expected =
      args.frame.has_expected ? args.frame.expected_m
                              : DefaultExpectedFaceCenter(options.envelope, args.frame.side);
  const Localizer localizer(rig, options);
  if (!args.sequence.empty()) {
    return RunSequence(args, rig, localizer, config, expected);
  }
  if (!args.video.empty()) {
    return RunLive(args, rig, localizer, config, expected, OpenVideoFile(args.video, args.realtime),
                   args.realtime ? FrameQueue::Policy::kDropOldest : FrameQueue::Policy::kBlock);
  }
  if (!args.camera.empty()) {
    return RunLive(args, rig, localizer, config, expected,
                   OpenCamera(args.camera, args.camera_mode), FrameQueue::Policy::kDropOldest);
  }

  cv::Mat left, right;
  ReadStereoInput(args.input, rig, &left, &right);
  const LocalizeResult result = localizer.Localize(left, right, args.frame.side, expected);
  if (!args.json_path.empty()) {
    WriteText(args.json_path,
              WithKey(LocalizeJson(result), "config", ConfigJson(config, args.config_path)) + "\n");
  }
  if (!args.overlay_path.empty()) {
    WriteImage(args.overlay_path,
               DrawOverlay(localizer.RectifiedLeft(left), result, localizer.rectification(),
                           options.stereo.window.Model()));
  }
  if (result.status == Status::kBadInput) {
    std::cerr << "pallet locate: bad input: " << result.message << "\n";
    if (result.camera_hint.present)
      std::cerr << "pallet locate: camera hint: " << result.camera_hint.advice << "\n";
    return 1;
  }
  PrintSummary(result);
  return result.status == Status::kFound ? 0 : kExitNotFound;
}

}  // namespace

int RunLocate(const Args& args) {
  return RunSubcommand<LocateArgs>("locate", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
