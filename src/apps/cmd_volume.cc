// pallet check-volume --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence DIR|VIDEO)
//                     --volume-mm W,H,D
//                     (--above-beam [--expect-mm X,Y,Z] | --center-mm X,Y,Z)
//                     [--config FILE.yaml] [--json OUT] [--overlay OUT.png]
#include <cstdio>
#include <iostream>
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
#include "pallet/rack/config.h"
#include "pallet/rack/volume.h"

#include "pallet/core/rectified_camera.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet check-volume --rig RIG.yaml (--left L --right R | --sbs FRAME |\n"
    "                           --sequence PATH)\n"
    "                           --volume-mm W,H,D (--above-beam [--expect-mm X,Y,Z] |\n"
    "                           --center-mm X,Y,Z) [--config FILE.yaml] [--json OUT]\n"
    "                           [--overlay OUT.png]\n"
    "  is a box of the slot free? from one stereo frame: free, occupied (with what occupies\n"
    "  it: its size and position) or cannot_tell (with the reason: too little of it seen)\n"
    "  --rig        the rig the images come from (raw images for a raw rig)\n"
    "  --left/--right  the two images, or --sbs one side-by-side frame (left half, right half)\n"
    "  --sequence   a folder of frames (pairs named *left*/*right*, or side-by-side images) or a\n"
    "               side-by-side video: one JSON line per frame (to --json or stdout), a summary\n"
    "               on stderr; exits 0 once read to the end (1 when a video ends early)\n"
    "  --volume-mm  the box's width (along the beam), height and depth (into the rack), mm\n"
    "  --above-beam the box stands on the rack's front beam, its front 50 mm in front of the\n"
    "               beam's top front edge (a pallet's overhang); the beam is found first, its\n"
    "               edge expected at --expect-mm (camera frame, mm; default 0,72,1000)\n"
    "  --center-mm  or the box's centre in the camera frame (mm), its axes the camera's\n"
    "  --config     a YAML file setting options of the check and the beam by name (start from\n"
    "               `pallet config --defaults --rack`); the JSON records it under `config`\n"
    "  --json       writes the result as JSON; --overlay writes the overlay picture (the box,\n"
    "               what was seen through it in green, in it in red, hidden in orange,\n"
    "               unmeasured in blue; where a smallest object could stand unseen in\n"
    "               magenta)\n"
    "exit status: 0 free, 3 occupied, 4 cannot_tell, 1 bad input, 2 usage\n";

constexpr int kExitOccupied = 3;
constexpr int kExitCannotTell = 4;

struct VolumeArgs {
  StereoInputPaths input;
  std::string sequence;  // --sequence: a folder or a video
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  bool above_beam = false;
  Eigen::Vector3d expected_edge_m{0.0, 0.072, 1.0};
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  std::string config_path;
  std::string json_path;
  std::string overlay_path;
};

VolumeArgs ParseArgs(const Args& args) {
  const ArgParser parser(args,
                         {"rig", "left", "right", "sbs", "sequence", "volume-mm", "expect-mm",
                          "center-mm", "config", "json", "overlay"},
                         {"above-beam"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  VolumeArgs parsed;
  parsed.sequence = ParseSequencePath(parser);
  if (parsed.sequence.empty()) {
    parsed.input = ParseStereoInputPaths(parser);
  } else {
    parsed.input.rig_path = parser.Get("rig");
  }
  parsed.size_m = ParseMillimetres3(parser.Get("volume-mm"), "--volume-mm", "W,H,D");
  if (!(parsed.size_m.minCoeff() > 0)) throw UsageError("--volume-mm: the sizes must be > 0");
  parsed.above_beam = parser.Has("above-beam");
  if (parsed.above_beam == parser.Has("center-mm")) {
    throw UsageError("give either --above-beam or --center-mm");
  }
  if (parser.Has("expect-mm")) {
    if (!parsed.above_beam) throw UsageError("--expect-mm goes with --above-beam");
    parsed.expected_edge_m = ParseExpectMm(parser.Get("expect-mm"));
  }
  if (parser.Has("center-mm")) {
    parsed.center_m = ParseMillimetres3(parser.Get("center-mm"), "--center-mm", "X,Y,Z");
  }
  parsed.config_path = parser.Get("config", "");
  if (parser.Has("json")) parsed.json_path = parser.Get("json");
  if (parser.Has("overlay")) parsed.overlay_path = parser.Get("overlay");
  return parsed;
}

void Mm3(JsonWriter* json, const char* key, const Eigen::Vector3d& mm) {
  json->Key(key).Numbers({mm.x(), mm.y(), mm.z()});
}

std::string VolumeJson(const VolumeResult& r) {
  JsonWriter json;
  json.BeginObject();
  json.Key("status").Value(ToString(r.status));
  json.Key("message").Value(r.message);
  json.Key("volume").BeginObject();
  json.Key("camera_from_volume").BeginArray();
  const Eigen::Matrix4d m = r.box.camera_from_volume.matrix();
  for (int row = 0; row < 4; ++row) json.Numbers({m(row, 0), m(row, 1), m(row, 2), m(row, 3)});
  json.EndArray();
  Mm3(&json, "size_mm", r.box.size_m * 1000.0);
  json.Key("on_beam").Value(r.on_beam);
  json.EndObject();
  if (r.on_beam) {
    json.Key("beam").BeginObject();
    json.Key("status").Value(ToString(r.beam.status));
    if (r.beam.status == Status::kFound) {
      Mm3(&json, "edge_mm", r.beam.edge_m * 1000.0);
      json.Key("yaw_deg").Value(r.beam.angles.yaw_deg);
      json.Key("height_sigma_mm").Value(r.beam.height_sigma_mm);
      json.Key("depth_sigma_mm").Value(r.beam.depth_sigma_mm);
    } else {
      json.Key("message").Value(r.beam.message);
    }
    json.EndObject();
  }
  json.Key("objects").BeginArray();
  for (const VolumeObject& o : r.objects) {
    json.BeginObject();
    json.Key("kind").Value(o.kind);
    Mm3(&json, "size_mm", o.size_mm);
    Mm3(&json, "center_mm", o.center_m * 1000.0);
    Mm3(&json, "min_in_volume_mm", o.min_mm);
    Mm3(&json, "max_in_volume_mm", o.max_mm);
    json.Key("pixels").Value(o.pixels);
    json.Key("bounds_px")
        .Numbers({static_cast<double>(o.bounds_px.x), static_cast<double>(o.bounds_px.y),
                  static_cast<double>(o.bounds_px.width), static_cast<double>(o.bounds_px.height)});
    json.EndObject();
  }
  json.EndArray();
  WriteCameraHint(json, r.camera_hint);
  json.Key("in_view_share").Value(r.in_view_share);
  json.Key("seen_share").Value(r.seen_share);
  json.Key("occupied_share").Value(r.occupied_share);
  json.Key("hidden_share").Value(r.hidden_share);
  json.Key("unmeasured_share").Value(r.unmeasured_share);
  json.Key("largest_unseen_square_px").Value(r.largest_unseen_square_px);
  json.Key("smallest_object_image_px").Value(r.smallest_object_image_px);
  json.Key("hiding_place_found").Value(r.hiding_place_found);
  if (r.hiding_place_found) {
    json.Key("hiding_place_depth_mm").Value(r.hiding_place_depth_mm);
    const cv::Rect& h = r.hiding_place_px;
    json.Key("hiding_place_px")
        .Numbers({static_cast<double>(h.x), static_cast<double>(h.y), static_cast<double>(h.width),
                  static_cast<double>(h.height)});
  }
  json.Key("unseen_flat_strip").Value(r.unseen_flat_strip);
  json.Key("flat_object_image_px")
      .Numbers({static_cast<double>(r.flat_object_image_px.width),
                static_cast<double>(r.flat_object_image_px.height)});
  json.Key("image_pixels").Value(r.image_pixels);
  const cv::Rect& w = r.window_px;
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

// The rectified left image, each pixel of the box's image tinted by what its line of sight did,
// the box's edges (white), the objects' bounds (red), where the smallest object could stand
// unseen (magenta) and the verdict.
cv::Mat VolumeOverlay(const cv::Mat& rectified_left, const VolumeResult& r,
                      const Rectification& rectification) {
  cv::Mat picture = OverlayBackground(rectified_left);
  static const cv::Vec3b kTint[] = {
      {0, 0, 0}, {0, 200, 0}, {0, 0, 255}, {0, 150, 255}, {255, 120, 0}};
  const cv::Rect image(0, 0, picture.cols, picture.rows);
  for (int y = 0; y < r.sight.rows; ++y) {
    for (int x = 0; x < r.sight.cols; ++x) {
      const uint8_t s = r.sight.at<uint8_t>(y, x);
      if (s == VolumeResult::kOutside || s > VolumeResult::kUnmeasured) continue;
      const cv::Rect cell =
          cv::Rect(r.window_px.x + x * r.scale, r.window_px.y + y * r.scale, r.scale, r.scale) &
          image;
      for (int v = cell.y; v < cell.br().y; ++v) {
        for (int u = cell.x; u < cell.br().x; ++u) {
          cv::Vec3b& p = picture.at<cv::Vec3b>(v, u);
          for (int c = 0; c < 3; ++c) p[c] = static_cast<uint8_t>((p[c] * 5 + kTint[s][c] * 3) / 8);
        }
      }
    }
  }
  // The box's twelve edges, where every corner is in front of the camera.
  const RectifiedCamera cam(rectification);
  std::vector<cv::Point2d> corners;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1 ? 0.5 : -0.5), (i & 2 ? 0.5 : -0.5), (i & 4 ? 0.5 : -0.5));
    const Eigen::Vector3d p = r.box.camera_from_volume * c.cwiseProduct(r.box.size_m);
    if (!(p.z() > 0)) break;
    const Eigen::Vector2d uv = cam.Project(p);
    corners.emplace_back(uv.x(), uv.y());
  }
  for (int i = 0; corners.size() == 8 && i < 8; ++i) {
    for (int bit : {1, 2, 4}) {
      if (!(i & bit)) {
        cv::line(picture, corners[i], corners[i | bit], cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      }
    }
  }
  for (const VolumeObject& o : r.objects)
    cv::rectangle(picture, o.bounds_px, cv::Scalar(0, 0, 255), 2);
  // Where the smallest object could stand unseen (cannot_tell): magenta.
  if (r.hiding_place_found) cv::rectangle(picture, r.hiding_place_px, cv::Scalar(255, 0, 255), 2);
  const cv::Scalar colour = r.status == VolumeStatus::kFree       ? cv::Scalar(0, 220, 0)
                            : r.status == VolumeStatus::kOccupied ? cv::Scalar(0, 0, 255)
                                                                  : cv::Scalar(0, 140, 255);
  cv::putText(picture, ToString(r.status), cv::Point(10, 30), cv::FONT_HERSHEY_SIMPLEX, 0.8, colour,
              2);
  return picture;
}

VolumeResult CheckFrame(const VolumeArgs& args, const VolumeChecker& checker, const cv::Mat& left,
                        const cv::Mat& right) {
  if (args.above_beam) return checker.CheckOnBeam(left, right, args.size_m, args.expected_edge_m);
  VolumeBox box;
  box.camera_from_volume = Pose(Eigen::Translation3d(args.center_m));
  box.size_m = args.size_m;
  return checker.Check(left, right, box);
}

// One JSON line per frame of the sequence.
int RunSequence(const VolumeArgs& args, const StereoRig& rig, const VolumeChecker& checker,
                const std::string& config_json) {
  SequenceLines lines(args.json_path);
  auto emit = [&](const VolumeResult& r, const std::string& source) {
    lines.Emit(WithKey(VolumeJson(r), "config", config_json), ToString(r.status), source);
  };
  const bool complete = ForEachFrame(
      args.sequence, rig, args.input.rig_path,
      [&](const cv::Mat& left, const cv::Mat& right, const std::string& source) {
        emit(CheckFrame(args, checker, left, right), source);
      },
      [&](const std::string& why, const std::string& source) {
        VolumeResult bad;
        bad.message = why;  // bad_input
        emit(bad, source);
      });
  lines.PrintCounts("check-volume");
  return complete ? 0 : 1;
}

int Run(const VolumeArgs& args) {
  const StereoRig rig = ReadStereoRig(args.input.rig_path);
  for (const std::string& warning : CheckRigUnits(rig).warnings) {
    std::cerr << "pallet check-volume: warning: " << warning << "\n";
  }
  const RackConfig config =
      args.config_path.empty() ? RackConfig() : ReadRackConfig(args.config_path);
  const std::string config_json = ConfigJson(config, args.config_path);
  const VolumeChecker checker(rig, config.volume);
  if (!args.sequence.empty()) return RunSequence(args, rig, checker, config_json);
  cv::Mat left, right;
  ReadStereoInput(args.input, rig, &left, &right);
  const VolumeResult result = CheckFrame(args, checker, left, right);
  if (!args.overlay_path.empty()) {
    WriteImage(args.overlay_path,
               VolumeOverlay(checker.RectifiedLeft(left), result, checker.rectification()));
  }
  if (!args.json_path.empty()) {
    WriteText(args.json_path, WithKey(VolumeJson(result), "config", config_json));
  }
  if (result.status == VolumeStatus::kBadInput) {
    std::cerr << "pallet check-volume: bad input: " << result.message << "\n";
    return 1;
  }
  std::cout << ToString(result.status) << ": " << result.message << "\n";
  if (result.status == VolumeStatus::kFree) return 0;
  return result.status == VolumeStatus::kOccupied ? kExitOccupied : kExitCannotTell;
}

}  // namespace

int RunCheckVolume(const Args& args) {
  return RunSubcommand<VolumeArgs>("check-volume", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
