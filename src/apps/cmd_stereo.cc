// pallet stereo --rig RIG.yaml (--left L --right R | --sbs FRAME) [--side short|long]
//               [--expect-mm X,Y,Z] --out DIR
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"
#include "../core/json_writer.h"
#include "args.h"
#include "commands.h"
#include "frame_input.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"
#include "pallet/core/status.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/stereo/point_cloud.h"
#include "pallet/stereo/search_window.h"
#include "pallet/stereo/stereo_matcher.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet stereo --rig RIG.yaml (--left L --right R | --sbs FRAME) [--side short|long]\n"
    "                     [--expect-mm X,Y,Z] --out DIR\n"
    "  computes the disparity and the point cloud of the search window of one stereo frame\n"
    "  --rig        the rig the images come from (raw images for a raw rig)\n"
    "  --left/--right  the two images, or --sbs one side-by-side frame (left half, right half)\n"
    "  --side       the pallet side expected (default short)\n"
    "  --expect-mm  the expected centre of the face in the camera frame, millimetres\n"
    "               (default 0,0,<nominal distance of the side>)\n"
    "  writes disparity.tiff, disparity.png, cloud.ply, cloud.pcd and stereo.json into DIR\n";

struct StereoArgs {
  std::string rig_path;
  std::string left_path;
  std::string right_path;
  std::string sbs_path;
  std::string out;
  FrameExpectation frame;  // --side, --expect-mm
};

StereoArgs ParseArgs(const Args& args) {
  const ArgParser parser(args, {"rig", "left", "right", "sbs", "side", "expect-mm", "out"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  StereoArgs parsed;
  parsed.rig_path = parser.Get("rig");
  parsed.out = parser.Get("out");
  const bool pair = parser.Has("left") || parser.Has("right");
  if (pair && parser.Has("sbs")) {
    throw UsageError("give either --left and --right or --sbs, not both");
  }
  if (!pair && !parser.Has("sbs")) throw UsageError("give --left and --right, or --sbs");
  if (pair) {
    if (!parser.Has("left") || !parser.Has("right")) {
      throw UsageError("--left and --right go together");
    }
    parsed.left_path = parser.Get("left");
    parsed.right_path = parser.Get("right");
  } else {
    parsed.sbs_path = parser.Get("sbs");
  }
  parsed.frame = ParseFrameExpectation(parser);
  return parsed;
}

// The disparity map on the full rectified left image, NaN where invalid or outside the window.
cv::Mat FullSizeDisparity(const DisparityMap& map, cv::Size image_size) {
  cv::Mat full(image_size, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  if (map.disparity_px.empty() || map.disparity_px.size() != map.roi_px.size() ||
      map.disparity_px.type() != CV_32F) {
    return full;
  }
  const cv::Rect inside = map.roi_px & cv::Rect(cv::Point(0, 0), image_size);
  if (inside.area() == 0) return full;
  const cv::Rect in_map(inside.tl() - map.roi_px.tl(), inside.size());
  cv::Mat source = map.disparity_px(in_map).clone();
  if (!map.valid.empty() && map.valid.size() == map.roi_px.size()) {
    source.setTo(std::numeric_limits<float>::quiet_NaN(), map.valid(in_map) == 0);
  }
  source.copyTo(full(inside));
  return full;
}

// The picture of the result: the rectified left image in grey (the window only, unless the rig
// is already rectified and the whole input is the rectified image), the valid disparities
// colour-mapped over the window's disparity range, and the window's rectangle.
cv::Mat DisparityPicture(const StereoResult& result, const cv::Mat& full_disparity,
                         const cv::Mat& rectified_left_grey) {
  const cv::Size size = full_disparity.size();
  const cv::Rect image_rect(cv::Point(0, 0), size);
  const cv::Rect window = result.window.roi_px & image_rect;
  cv::Mat grey(size, CV_32F, cv::Scalar(0.0));
  if (!rectified_left_grey.empty() && rectified_left_grey.size() == size) {
    rectified_left_grey.copyTo(grey);
  } else if (!result.left_rectified_roi.empty() &&
             result.left_rectified_roi.size() == result.window.roi_px.size() &&
             window == result.window.roi_px) {
    result.left_rectified_roi.convertTo(grey(window), CV_32F);
  }
  // Stretch the grey values of the window (or of the whole image) to 8 bits.
  double lo = 0.0, hi = 0.0;
  cv::minMaxLoc(window.area() > 0 ? grey(window) : grey, &lo, &hi);
  cv::Mat picture;
  cv::cvtColor(StretchToEightBit(grey, lo, hi), picture, cv::COLOR_GRAY2BGR);

  const double d_lo = result.window.min_disparity_px;
  const double d_hi = result.window.max_disparity_px;
  if (d_hi > d_lo) {
    cv::Mat colour;
    cv::applyColorMap(StretchToEightBit(full_disparity, d_lo, d_hi), colour, cv::COLORMAP_TURBO);
    const cv::Mat valid = full_disparity == full_disparity;  // false for NaN
    colour.copyTo(picture, valid);
  }
  if (window.area() > 0) {
    cv::rectangle(picture,
                  cv::Rect(window.x - 1, window.y - 1, window.width + 2, window.height + 2),
                  cv::Scalar(255, 255, 255), 1);
  }
  return picture;
}

std::string StereoJson(const StereoResult& result, PalletSide side,
                       const Eigen::Vector3d& expected_m, cv::Size image_size, int valid_pixels) {
  const auto rect = [](const cv::Rect& r) {
    return std::vector<double>{static_cast<double>(r.x), static_cast<double>(r.y),
                               static_cast<double>(r.width), static_cast<double>(r.height)};
  };
  JsonWriter json;
  json.BeginObject();
  json.Key("status").Value(result.ok ? "ok" : ToString(Status::kBadInput));
  json.Key("message").Value(result.message);
  json.Key("side").Value(ToString(side));
  json.Key("expected_face_center_mm")
      .Numbers({expected_m.x() * 1e3, expected_m.y() * 1e3, expected_m.z() * 1e3});
  json.Key("image_size_px")
      .Numbers({static_cast<double>(image_size.width), static_cast<double>(image_size.height)});
  json.Key("window").BeginObject();
  json.Key("roi_px").Numbers(rect(result.window.roi_px));
  json.Key("min_disparity_px").Value(result.window.min_disparity_px);
  json.Key("max_disparity_px").Value(result.window.max_disparity_px);
  json.Key("min_depth_m").Value(result.window.min_depth_m);
  json.Key("max_depth_m").Value(result.window.max_depth_m);
  json.EndObject();
  json.Key("disparity_roi_px").Numbers(rect(result.disparity.roi_px));
  json.Key("valid_pixels").Value(valid_pixels);
  json.Key("window_pixels").Value(result.disparity.roi_px.area());
  json.Key("timing_ms").BeginObject();
  for (const auto& [stage, ms] : result.timings.stages_ms) json.Key(stage).Value(ms);
  json.Key("total").Value(result.timings.TotalMs());
  json.EndObject();
  json.EndObject();
  return json.str() + "\n";
}

void PrintSummary(const StereoResult& result, const Eigen::Vector3d& expected_m, PalletSide side,
                  int valid_pixels, const std::string& out) {
  const SearchWindow& w = result.window;
  const int window_pixels = std::max(1, result.disparity.roi_px.area());
  char line[512];
  std::snprintf(line, sizeof(line), "%s side, face expected at (%.1f, %.1f, %.1f) mm\n",
                ToString(side), expected_m.x() * 1e3, expected_m.y() * 1e3, expected_m.z() * 1e3);
  std::cout << line;
  std::snprintf(line, sizeof(line),
                "window: %dx%d px at (%d, %d), disparity %.1f-%.1f px, depth %.3f-%.3f m\n",
                w.roi_px.width, w.roi_px.height, w.roi_px.x, w.roi_px.y, w.min_disparity_px,
                w.max_disparity_px, w.min_depth_m, w.max_depth_m);
  std::cout << line;
  std::snprintf(line, sizeof(line), "valid: %d of %d pixels (%.1f%%)\n", valid_pixels,
                result.disparity.roi_px.area(), 100.0 * valid_pixels / window_pixels);
  std::cout << line << "timing:";
  for (const auto& [stage, ms] : result.timings.stages_ms) {
    std::snprintf(line, sizeof(line), " %s %.1f ms,", stage.c_str(), ms);
    std::cout << line;
  }
  std::snprintf(line, sizeof(line), " total %.1f ms\n", result.timings.TotalMs());
  std::cout << line;
  std::cout << "wrote " << out
            << "/{disparity.tiff, disparity.png, cloud.ply, cloud.pcd, stereo.json}\n";
}

// stereo.json with the status and the message of a run that did not get to the depth stage's
// result (bad input), so no earlier run's result stays in the folder.
void WriteBadInputJson(const std::string& path, const std::string& message, PalletSide side) {
  JsonWriter json;
  json.BeginObject();
  json.Key("status").Value(ToString(Status::kBadInput));
  json.Key("message").Value(message);
  json.Key("side").Value(ToString(side));
  json.EndObject();
  std::ofstream out(path);
  out << json.str() << "\n";
}

int RunOnce(const StereoArgs& args);

// The output folder is made (and found writable) before the work starts; stereo.json is written
// for bad input too.
int Run(const StereoArgs& args) {
  std::error_code error;
  std::filesystem::create_directories(args.out, error);
  if (error) throw InputError(args.out + ": cannot create the directory: " + error.message());
  const std::string json_path = args.out + "/stereo.json";
  CheckWritable(json_path, "stereo.json");
  try {
    const int status = RunOnce(args);
    return status;
  } catch (const std::exception& e) {
    WriteBadInputJson(json_path, e.what(), args.frame.side);
    throw;
  }
}

int RunOnce(const StereoArgs& args) {
  const StereoRig rig = ReadStereoRig(args.rig_path);
  for (const std::string& warning : CheckRigUnits(rig).warnings) {
    std::cerr << "pallet stereo: warning: " << warning << "\n";
  }
  cv::Mat left, right;
  ReadStereoInput({args.left_path, args.right_path, args.sbs_path, args.rig_path}, rig, &left,
                  &right);

  const StereoOptions options;
  const EnvelopeOptions envelope;
  const Eigen::Vector3d expected_m = args.frame.has_expected
                                         ? args.frame.expected_m
                                         : DefaultExpectedFaceCenter(envelope, args.frame.side);
  const StereoMatcher matcher(rig, options, envelope);
  StereoResult result = matcher.Run(left, right, args.frame.side, expected_m);
  if (!result.ok) {
    WriteBadInputJson(args.out + "/stereo.json", result.message, args.frame.side);
    std::cerr << "pallet stereo: " << result.message << "\n";
    return 1;
  }
  if (result.cloud.points_m.empty() && !result.disparity.disparity_px.empty()) {
    result.cloud = MakeOrganizedCloud(result.disparity, matcher.rectification());
  }

  const cv::Size image_size = rig.image_size;  // rectification keeps the image size
  const cv::Mat full_disparity = FullSizeDisparity(result.disparity, image_size);
  const int valid_pixels = cv::countNonZero(full_disparity == full_disparity);
  // For a rectified rig the input is the rectified image: the picture can show all of it.
  const cv::Mat rectified_left_grey = rig.IsRectified() ? ToGreyFloat(left) : cv::Mat();

  WriteImage(args.out + "/disparity.tiff", full_disparity);
  WriteImage(args.out + "/disparity.png",
             DisparityPicture(result, full_disparity, rectified_left_grey));
  WriteCloud(args.out + "/cloud.ply", result.cloud);
  WriteCloud(args.out + "/cloud.pcd", result.cloud);
  const std::string json_path = args.out + "/stereo.json";
  std::ofstream json(json_path);
  json << StereoJson(result, args.frame.side, expected_m, image_size, valid_pixels);
  json.close();
  if (!json) throw InputError(json_path + ": cannot write");

  PrintSummary(result, expected_m, args.frame.side, valid_pixels, args.out);
  return 0;
}

}  // namespace

int RunStereo(const Args& args) {
  return RunSubcommand<StereoArgs>("stereo", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
