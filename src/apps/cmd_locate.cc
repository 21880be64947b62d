// pallet locate --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence DIR|VIDEO)
//               [--side short|long] [--expect-mm X,Y,Z] [--truck-from-camera FILE]
//               [--config FILE.yaml] [--json OUT] [--overlay OUT.png]
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "args.h"
#include "commands.h"
#include "frame_input.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"
#include "pallet/core/json_writer.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/locate/config.h"
#include "pallet/locate/localizer.h"
#include "pallet/locate/pose_filter.h"
#include "pallet/locate/report.h"

namespace pallet::apps {
namespace {

namespace fs = std::filesystem;

const char kUsage[] =
    "usage: pallet locate --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence PATH)\n"
    "                     [--side short|long] [--expect-mm X,Y,Z] [--truck-from-camera FILE]\n"
    "                     [--config FILE.yaml] [--json OUT] [--overlay OUT.png]\n"
    "  finds the EUR pallet in one stereo frame and prints its pose and pockets\n"
    "  --rig        the rig the images come from (raw images for a raw rig)\n"
    "  --left/--right  the two images, or --sbs one side-by-side frame (left half, right half)\n"
    "  --sequence   a folder of frames (pairs named *left*/*right*, or side-by-side images) or a\n"
    "               video of side-by-side frames: one JSON line per frame, to --json or stdout,\n"
    "               with `filtered`: the poses of the frames so far fused (a truck standing\n"
    "               still; restarted when the pose jumps or a frame shows no pallet)\n"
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
    "  its header announced)\n";

constexpr int kExitNotFound = 3;

struct LocateArgs {
  StereoInputPaths input;
  std::string sequence;
  FrameExpectation frame;  // --side, --expect-mm
  std::string truck_path;
  std::string config_path;
  std::string json_path;
  std::string overlay_path;
};

LocateArgs ParseArgs(const Args& args) {
  const ArgParser parser(args, {"rig", "left", "right", "sbs", "sequence", "side", "expect-mm",
                                "truck-from-camera", "config", "json", "overlay"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  LocateArgs parsed;
  parsed.input.rig_path = parser.Get("rig");
  const bool pair = parser.Has("left") || parser.Has("right");
  const int sources =
      (pair ? 1 : 0) + (parser.Has("sbs") ? 1 : 0) + (parser.Has("sequence") ? 1 : 0);
  if (sources == 0) throw UsageError("give --left and --right, --sbs or --sequence");
  if (sources > 1) throw UsageError("give one of --left/--right, --sbs and --sequence");
  if (pair) {
    if (!parser.Has("left") || !parser.Has("right")) {
      throw UsageError("--left and --right go together");
    }
    parsed.input.left_path = parser.Get("left");
    parsed.input.right_path = parser.Get("right");
  }
  parsed.input.sbs_path = parser.Get("sbs", "");
  parsed.sequence = parser.Get("sequence", "");
  parsed.frame = ParseFrameExpectation(parser);
  parsed.truck_path = parser.Get("truck-from-camera", "");
  parsed.config_path = parser.Get("config", "");
  parsed.json_path = parser.Get("json", "");
  parsed.overlay_path = parser.Get("overlay", "");
  if (!parsed.sequence.empty() && !parsed.overlay_path.empty()) {
    throw UsageError("--overlay is for one frame, not a --sequence");
  }
  return parsed;
}

void PrintSummary(const LocalizeResult& r, const Pose* truck) {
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
    if (truck) {
      const ForkAdjustment f = ComputeForkAdjustment(*truck, p);
      std::printf(
          "  fork adjustment: side shift %+.1f mm, lift %+.1f mm, travel %.1f mm, yaw %+.3f deg\n",
          f.side_shift_mm, f.lift_mm, f.travel_mm, f.yaw_deg);
    }
  }
  std::printf("timing:");
  for (const auto& [stage, ms] : r.timings.stages_ms) std::printf(" %s %.1f,", stage.c_str(), ms);
  std::printf(" total %.1f ms\n", r.timings.TotalMs());
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw InputError(path + ": cannot write");
}

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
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

// `json` (an object) with one more key at its end.
std::string WithKey(std::string json, const std::string& key, const std::string& value_json) {
  json.pop_back();  // the closing brace
  return json + ", \"" + key + "\": " + value_json + "}";
}

std::string WithSource(const std::string& json, int index, const std::string& source) {
  // {"frame": i, "source": "...", ...the result's keys}
  JsonWriter head;
  head.BeginObject().Key("frame").Value(index).Key("source").Value(source).EndObject();
  std::string h = head.str();
  h.pop_back();  // the closing brace
  return h + ", " + json.substr(1);
}

// The frames of a sequence: (source name, reader). A reader fills left/right or throws.
struct SequenceFrame {
  std::string name;
  std::string left, right, sbs;  // files
  std::string orphan;            // why the frame cannot be read (an image without its partner)
};

bool IsImageFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
         ext == ".pgm" || ext == ".ppm" || ext == ".bmp";
}

// The frames of a folder: pairs named *left*/*right* (in any case), or side-by-side images. An
// image of a pair without its partner is a frame of its own, reported as bad_input by name.
std::vector<SequenceFrame> ListFolder(const std::string& folder) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (IsImageFile(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<SequenceFrame> frames;
  bool pairs = false;
  for (const fs::path& f : files) {
    const std::string lower = Lower(f.filename().string());
    pairs |= lower.find("left") != std::string::npos || lower.find("right") != std::string::npos;
  }
  // The files by their lower-case name, to find a partner whatever its case.
  std::map<std::string, fs::path> by_lower;
  for (const fs::path& f : files) by_lower[Lower(f.filename().string())] = f;
  for (const fs::path& f : files) {
    const std::string name = f.filename().string();
    const std::string lower = Lower(name);
    SequenceFrame frame;
    frame.name = name;
    if (!pairs) {
      frame.sbs = f.string();
      frames.push_back(frame);
      continue;
    }
    const size_t at_left = lower.find("left");
    const size_t at_right = lower.find("right");
    if (at_left != std::string::npos) {
      std::string partner = lower;
      partner.replace(at_left, 4, "right");
      const auto found = by_lower.find(partner);
      frame.left = f.string();
      if (found == by_lower.end()) {
        frame.orphan = "no right image for " + name;
      } else {
        frame.right = found->second.string();
      }
    } else if (at_right != std::string::npos) {
      std::string partner = lower;
      partner.replace(at_right, 5, "left");
      if (by_lower.count(partner)) continue;  // taken with its left image
      frame.orphan = "no left image for " + name;
    } else {
      frame.orphan = name + " is neither a left nor a right image (the folder holds pairs)";
    }
    frames.push_back(frame);
  }
  return frames;
}

int RunSequence(const LocateArgs& args, const StereoRig& rig, const Localizer& localizer,
                const LocateConfig& config, const Eigen::Vector3d& expected, const Pose* truck) {
  std::ofstream file;
  if (!args.json_path.empty()) {
    file.open(args.json_path);
    if (!file) throw InputError(args.json_path + ": cannot write");
  }
  std::ostream& out = args.json_path.empty() ? std::cout : file;
  std::map<std::string, int> counts;
  int index = 0;
  bool ended_early = false;
  // A truck standing still: the frames' poses fused (reset by a frame without a pallet, restarted
  // when the pose jumps).
  PoseFilter filter(config.pose_filter);
  const std::string config_json = ConfigJson(config, args.config_path);
  auto emit = [&](const LocalizeResult& r, const std::string& source) {
    std::string json = WithSource(LocalizeJson(r, truck), index++, source);
    json = WithKey(json, "filtered", FilteredPoseJson(filter.Add(r)));
    out << WithKey(json, "config", config_json) << "\n";
    out.flush();
    ++counts[ToString(r.status)];
  };
  auto localize = [&](const cv::Mat& left, const cv::Mat& right) {
    return localizer.Localize(left, right, args.frame.side, expected);
  };
  const fs::path path(args.sequence);
  std::error_code error;
  if (fs::is_directory(path, error)) {
    const std::vector<SequenceFrame> frames = ListFolder(args.sequence);
    if (frames.empty()) throw InputError(args.sequence + ": no image files in the folder");
    for (const SequenceFrame& f : frames) {
      if (!f.orphan.empty()) {
        emit(BadFrame(args, expected, f.orphan), f.name);
        continue;
      }
      cv::Mat left, right;
      try {
        ReadStereoInput({f.left, f.right, f.sbs, args.input.rig_path}, rig, &left, &right);
      } catch (const InputError& e) {
        emit(BadFrame(args, expected, e.what()), f.name);
        continue;
      }
      emit(localize(left, right), f.name);
    }
  } else if (fs::is_regular_file(path, error)) {
    cv::VideoCapture video;
    try {
      video.open(args.sequence);
    } catch (const cv::Exception&) {
    }
    if (!video.isOpened()) throw InputError(args.sequence + ": cannot be opened as a video");
    const double announced = video.get(cv::CAP_PROP_FRAME_COUNT);
    for (;;) {
      cv::Mat frame;
      bool ok = false;
      try {
        ok = video.read(frame);
      } catch (const cv::Exception&) {
        ok = false;
      }
      if (!ok || frame.empty()) break;
      const std::string name = args.sequence + "#" + std::to_string(index);
      cv::Mat left, right;
      try {
        SplitSideBySide(frame, &left, &right);
        if (left.size() != rig.image_size) {
          throw InputError("the frame is " + SizeText(frame.size()) + ", two views of " +
                           SizeText(left.size()) + ", but the rig is calibrated for " +
                           SizeText(rig.image_size) + " images");
        }
      } catch (const InputError& e) {
        emit(BadFrame(args, expected, e.what()), name);
        continue;
      }
      emit(localize(left, right), name);
    }
    if (index == 0) throw InputError(args.sequence + ": the video has no frame that can be read");
    if (announced > 0 && index < static_cast<int>(announced)) {
      // A truncated file: its header announced more frames than could be read.
      const int read = index;
      emit(BadFrame(args, expected,
                    "the video ended early: " + std::to_string(read) + " of " +
                        std::to_string(static_cast<int>(announced)) +
                        " frames announced by its header could be read"),
           args.sequence + "#end");
      std::cerr << "pallet locate: " << args.sequence << ": the stream ended early after " << read
                << " of " << static_cast<int>(announced) << " frames\n";
      ended_early = true;
    }
  } else {
    throw InputError(args.sequence + ": no such folder or video file");
  }
  std::cerr << "pallet locate: " << index << " frames:";
  for (const auto& [status, n] : counts) std::cerr << " " << status << " " << n;
  std::cerr << "\n";
  return ended_early ? 1 : 0;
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
    if (!args.json_path.empty() && args.sequence.empty()) {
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
  std::unique_ptr<Pose> truck;
  if (!args.truck_path.empty())
    truck = std::make_unique<Pose>(ReadTruckFromCamera(args.truck_path));
  const LocateConfig config =
      args.config_path.empty() ? LocateConfig() : ReadLocateConfig(args.config_path);
  const LocalizerOptions& options = config.localizer;
  const Eigen::Vector3d expected =
      args.frame.has_expected
          ? args.frame.expected_m
          : DefaultExpectedFaceCenter(options.stereo.window.envelope, args.frame.side);
  const Localizer localizer(rig, options);
  if (!args.sequence.empty())
    return RunSequence(args, rig, localizer, config, expected, truck.get());

  cv::Mat left, right;
  ReadStereoInput(args.input, rig, &left, &right);
  const LocalizeResult result = localizer.Localize(left, right, args.frame.side, expected);
  if (!args.json_path.empty()) {
    WriteText(args.json_path, WithKey(LocalizeJson(result, truck.get()), "config",
                                      ConfigJson(config, args.config_path)) +
                                  "\n");
  }
  if (!args.overlay_path.empty()) {
    WriteImage(args.overlay_path,
               DrawOverlay(RectifiedLeftImage(rig, left), result, localizer.rectification()));
  }
  if (result.status == Status::kBadInput) {
    std::cerr << "pallet locate: bad input: " << result.message << "\n";
    if (result.camera_hint.present)
      std::cerr << "pallet locate: camera hint: " << result.camera_hint.advice << "\n";
    return 1;
  }
  PrintSummary(result, truck.get());
  return result.status == Status::kFound ? 0 : kExitNotFound;
}

}  // namespace

int RunLocate(const Args& args) {
  return RunSubcommand<LocateArgs>("locate", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
