// pallet rack --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence DIR|VIDEO)
//             [--expect-mm X,Y,Z] [--config FILE.yaml] [--json OUT] [--overlay OUT.png]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/json_writer.h"
#include "args.h"
#include "commands.h"
#include "frame_input.h"
#include "frame_sequence.h"
#include "pallet/core/error.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/locate/report.h"
#include "pallet/rack/beam.h"
#include "pallet/rack/config.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet rack --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence PATH)\n"
    "                   [--expect-mm X,Y,Z] [--config FILE.yaml] [--json OUT]\n"
    "                   [--overlay OUT.png]\n"
    "  finds the rack's front beam in one stereo frame: its top front edge (camera_from_beam,\n"
    "  x along the edge, z into the rack), its height and depth with 1-sigma, and its yaw\n"
    "  --rig        the rig the images come from (raw images for a raw rig)\n"
    "  --left/--right  the two images, or --sbs one side-by-side frame (left half, right half)\n"
    "  --sequence   a folder of frames (pairs named *left*/*right*, or side-by-side images) or a\n"
    "               side-by-side video: one JSON line per frame (to --json or stdout), a summary\n"
    "               on stderr; exits 0 once read to the end (1 when a video ends early)\n"
    "  --expect-mm  where the top front edge is expected in the camera frame, millimetres\n"
    "               (default 0,72,1000: the beam under a pallet at the short side's nominal\n"
    "               950 mm)\n"
    "  --config     a YAML file setting options of the beam (volume.beam) by name (start from\n"
    "               `pallet config --defaults --rack`); the JSON records it under `config`\n"
    "  --json       writes the result as JSON; --overlay writes the overlay picture\n"
    "exit status: 0 found, 3 no_rack or low_confidence (the message says why), 1 bad input,\n"
    "  2 usage\n";

constexpr int kExitNotFound = 3;

struct RackArgs {
  StereoInputPaths input;
  std::string sequence;  // --sequence: a folder or a video
  bool has_expected = false;
  Eigen::Vector3d expected_m = Eigen::Vector3d::Zero();
  std::string config_path;
  std::string json_path;
  std::string overlay_path;
};

RackArgs ParseArgs(const Args& args) {
  const ArgParser parser(
      args, {"rig", "left", "right", "sbs", "sequence", "expect-mm", "config", "json", "overlay"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  RackArgs parsed;
  parsed.sequence = ParseSequencePath(parser);
  if (parsed.sequence.empty()) {
    parsed.input = ParseStereoInputPaths(parser);
  } else {
    parsed.input.rig_path = parser.Get("rig");
  }
  if (parser.Has("expect-mm")) {
    parsed.has_expected = true;
    parsed.expected_m = ParseExpectMm(parser.Get("expect-mm"));
  }
  parsed.config_path = parser.Get("config", "");
  if (parser.Has("json")) parsed.json_path = parser.Get("json");
  if (parser.Has("overlay")) parsed.overlay_path = parser.Get("overlay");
  return parsed;
}

std::string BeamJson(const BeamResult& r, const Eigen::Vector3d& expected) {
  JsonWriter json;
  json.BeginObject();
  json.Key("status").Value(ToString(r.status));
  json.Key("message").Value(r.message);
  WriteCameraHint(json, r.camera_hint);
  json.Key("expected_edge_mm")
      .Numbers({expected.x() * 1e3, expected.y() * 1e3, expected.z() * 1e3});
  if (r.status == Status::kFound || r.status == Status::kLowConfidence) {
    if (r.edge_columns > 0 && r.height_sigma_mm > 0) {
      json.Key("camera_from_beam").BeginArray();
      const Eigen::Matrix4d m = r.camera_from_beam.matrix();
      for (int row = 0; row < 4; ++row) json.Numbers({m(row, 0), m(row, 1), m(row, 2), m(row, 3)});
      json.EndArray();
      json.Key("edge_mm").Numbers({r.edge_m.x() * 1e3, r.edge_m.y() * 1e3, r.edge_m.z() * 1e3});
      json.Key("yaw_deg").Value(r.angles.yaw_deg);
      json.Key("pitch_deg").Value(r.angles.pitch_deg);
      json.Key("roll_deg").Value(r.angles.roll_deg);
      json.Key("sigma").BeginObject();
      json.Key("height_mm").Value(r.height_sigma_mm);
      json.Key("depth_mm").Value(r.depth_sigma_mm);
      json.Key("yaw_deg").Value(r.yaw_sigma_deg);
      json.Key("roll_deg").Value(r.roll_sigma_deg);
      json.EndObject();
    }
  }
  // The uprights beside the slot (BeamOptions::find_uprights): each one's inner edge along the
  // beam (the beam frame's x, mm) with its 1-sigma, or why it was not found; the free width
  // between them where both were.
  if (r.status == Status::kFound) {
    json.Key("uprights").BeginArray();
    for (int s = 0; s < 2; ++s) {
      const UprightEdge& u = r.uprights[s];
      json.BeginObject();
      json.Key("side").Value(s == 0 ? "left" : "right");
      json.Key("found").Value(u.found);
      if (u.found) {
        json.Key("x_mm").Value(u.x_m * 1e3);
        json.Key("sigma_mm").Value(u.x_sigma_mm);
        json.Key("face_behind_beam_mm").Value(u.depth_behind_face_mm);
      } else {
        json.Key("message").Value(u.message);
      }
      json.EndObject();
    }
    json.EndArray();
    if (std::isfinite(r.free_width_m)) {
      json.Key("free_width_mm").Value(r.free_width_m * 1e3);
      json.Key("free_width_sigma_mm").Value(r.free_width_sigma_mm);
    }
  }
  json.Key("face_share").Value(r.face_share);
  json.Key("edge_columns").Value(r.edge_columns);
  // Whether the outline was taken for the top's front edge (else its rear edge, the front edge
  // beam_depth_mm nearer), and where the face's texture started below it.
  json.Key("front_edge_seen").Value(r.front_edge_seen);
  json.Key("face_start_px").Value(r.face_start_px);
  json.Key("window_columns").Value(r.window_columns);
  const cv::Rect& w = r.window.roi_px;
  json.Key("window_px")
      .Numbers({static_cast<double>(w.x), static_cast<double>(w.y), static_cast<double>(w.width),
                static_cast<double>(w.height)});
  json.Key("timing_ms").BeginObject();
  for (const auto& [stage, ms] : r.timings.stages_ms) json.Key(stage).Value(ms);
  json.Key("total").Value(r.timings.TotalMs());
  json.EndObject();
  json.EndObject();
  return json.str() + "\n";
}

// The rectified left image with the window (white), the edge's points (green where found,
// orange otherwise) and the edge's line across the window.
cv::Mat BeamOverlay(const cv::Mat& rectified_left, const BeamResult& r) {
  cv::Mat picture = OverlayBackground(rectified_left);
  const cv::Rect& w = r.window.roi_px;
  if (w.area() > 0) cv::rectangle(picture, w, cv::Scalar(255, 255, 255), 1);
  const cv::Scalar colour =
      r.status == Status::kFound ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 140, 255);
  for (const cv::Point2f& p : r.edge_px) {
    cv::circle(picture, cv::Point(cvRound(p.x), cvRound(p.y)), 1, colour, cv::FILLED);
  }
  if (r.edge_px.size() >= 2) {
    cv::line(picture, r.edge_px.front(), r.edge_px.back(), colour, 1, cv::LINE_AA);
  }
  // The uprights' inner edges found (cyan).
  for (const UprightEdge& u : r.uprights) {
    if (u.found && u.line_px.size() >= 2) {
      cv::line(picture, u.line_px[0], u.line_px[1], cv::Scalar(255, 255, 0), 2, cv::LINE_AA);
    }
  }
  char text[256];
  if (r.status == Status::kFound) {
    std::snprintf(text, sizeof(text), "beam edge y %.1f z %.1f mm yaw %.2f deg", r.edge_m.y() * 1e3,
                  r.edge_m.z() * 1e3, r.angles.yaw_deg);
    if (std::isfinite(r.free_width_m)) {
      const size_t n = std::strlen(text);
      std::snprintf(text + n, sizeof(text) - n, ", free width %.1f mm", r.free_width_m * 1e3);
    }
  } else {
    std::snprintf(text, sizeof(text), "%s", ToString(r.status));
  }
  cv::putText(picture, text, cv::Point(10, 30), cv::FONT_HERSHEY_SIMPLEX, 0.8, colour, 2);
  return picture;
}

// One JSON line per frame of the sequence.
int RunSequence(const RackArgs& args, const StereoRig& rig, const BeamOptions& options,
                const std::string& config_json) {
  std::unique_ptr<BeamLocator> locator;
  try {
    locator = std::make_unique<BeamLocator>(rig, options);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());  // an expected edge the options cannot take
  }
  SequenceLines lines(args.json_path);
  auto emit = [&](const BeamResult& r, const std::string& source) {
    lines.Emit(WithKey(BeamJson(r, options.expected_edge_m), "config", config_json),
               ToString(r.status), source);
  };
  const bool complete = ForEachFrame(
      args.sequence, rig, args.input.rig_path,
      [&](const cv::Mat& left, const cv::Mat& right, const std::string& source) {
        emit(locator->Locate(left, right), source);
      },
      [&](const std::string& why, const std::string& source) {
        BeamResult bad;
        bad.status = Status::kBadInput;
        bad.message = why;
        emit(bad, source);
      });
  lines.PrintCounts("rack");
  return complete ? 0 : 1;
}

int Run(const RackArgs& args) {
  const StereoRig rig = ReadStereoRig(args.input.rig_path);
  for (const std::string& warning : CheckRigUnits(rig).warnings) {
    std::cerr << "pallet rack: warning: " << warning << "\n";
  }
  const RackConfig config =
      args.config_path.empty() ? RackConfig() : ReadRackConfig(args.config_path);
  const std::string config_json = ConfigJson(config, args.config_path);
  BeamOptions options = config.volume.beam;
  if (args.has_expected) options.expected_edge_m = args.expected_m;
  if (!args.sequence.empty()) return RunSequence(args, rig, options, config_json);
  BeamResult result;
  const Eigen::Vector3d expected = options.expected_edge_m;
  cv::Mat left, right;
  ReadStereoInput(args.input, rig, &left, &right);
  try {
    const BeamLocator locator(rig, options);
    result = locator.Locate(left, right);
  } catch (const std::invalid_argument& e) {
    // An expected edge the options cannot take (behind the camera, too near).
    result.status = Status::kBadInput;
    result.message = e.what();
  }
  if (!args.json_path.empty()) {
    WriteText(args.json_path, WithKey(BeamJson(result, expected), "config", config_json));
  }
  if (!args.overlay_path.empty()) {
    WriteImage(args.overlay_path, BeamOverlay(RectifiedLeftImage(rig, left), result));
  }
  if (result.status == Status::kBadInput) {
    std::cerr << "pallet rack: bad input: " << result.message << "\n";
    return 1;
  }
  std::cout << ToString(result.status) << ": " << result.message << "\n";
  if (result.status == Status::kFound) {
    char line[256];
    std::snprintf(line, sizeof(line),
                  "edge (%.1f, %.1f, %.1f) mm, 1-sigma height %.2f mm, depth %.2f mm; yaw %.3f "
                  "deg (1-sigma %.3f)\n",
                  result.edge_m.x() * 1e3, result.edge_m.y() * 1e3, result.edge_m.z() * 1e3,
                  result.height_sigma_mm, result.depth_sigma_mm, result.angles.yaw_deg,
                  result.yaw_sigma_deg);
    std::cout << line;
    for (int s = 0; s < 2; ++s) {
      const UprightEdge& u = result.uprights[s];
      if (u.found) {
        std::snprintf(line, sizeof(line), "%s upright's inner edge at x %.1f mm (1-sigma %.2f)\n",
                      s == 0 ? "left" : "right", u.x_m * 1e3, u.x_sigma_mm);
      } else {
        std::snprintf(line, sizeof(line), "%s upright not found: %s\n", s == 0 ? "left" : "right",
                      u.message.c_str());
      }
      std::cout << line;
    }
    if (std::isfinite(result.free_width_m)) {
      std::snprintf(line, sizeof(line), "free width %.1f mm (1-sigma %.2f)\n",
                    result.free_width_m * 1e3, result.free_width_sigma_mm);
      std::cout << line;
    }
  }
  return result.status == Status::kFound ? 0 : kExitNotFound;
}

}  // namespace

int RunRack(const Args& args) {
  return RunSubcommand<RackArgs>("rack", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
