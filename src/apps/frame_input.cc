#include "frame_input.h"

#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/grey_scale.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"

namespace pallet::apps {

Eigen::Vector3d ParseExpectMm(const std::string& text) {
  return ParseMillimetres3(text, "--expect-mm", "X,Y,Z");
}

Eigen::Vector3d ParseMillimetres3(const std::string& text, const std::string& option,
                                  const std::string& names) {
  const std::string what =
      option + " needs three finite numbers " + names + " in millimetres, got '" + text + "'";
  std::vector<double> values;
  std::stringstream stream(text);
  for (std::string item; std::getline(stream, item, ',');) {
    size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      throw UsageError(what);
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used != item.size() || !std::isfinite(value)) throw UsageError(what);
    values.push_back(value);
  }
  if (values.size() != 3 || (!text.empty() && text.back() == ',')) throw UsageError(what);
  return Eigen::Vector3d(values[0], values[1], values[2]) * 1e-3;
}

FrameExpectation ParseFrameExpectation(const ArgParser& parser) {
  FrameExpectation parsed;
  const std::string side = parser.Get("side", "short");
  if (!ParsePalletSide(side, &parsed.side)) {
    throw UsageError("--side must be 'short' or 'long', got '" + side + "'");
  }
  if (parser.Has("expect-mm")) {
    parsed.has_expected = true;
    parsed.expected_m = ParseExpectMm(parser.Get("expect-mm"));
  }
  return parsed;
}

std::string SizeText(cv::Size size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height) + " px";
}

std::string TypeText(const cv::Mat& image) {
  const char* depth = image.depth() == CV_8U ? "8-bit" : image.depth() == CV_16U ? "16-bit" : "";
  const std::string channels = image.channels() == 1   ? "grey"
                               : image.channels() == 3 ? "colour"
                               : image.channels() == 4
                                   ? "colour with alpha"
                                   : std::to_string(image.channels()) + "-channel";
  return std::string(*depth ? depth : "unusual-depth") + " " + channels;
}

void ReadStereoInput(const StereoInputPaths& args, const StereoRig& rig, cv::Mat* left,
                     cv::Mat* right) {
  if (args.sbs_path.empty()) {
    *left = ReadImage(args.left_path);
    *right = ReadImage(args.right_path);
    if (left->size() != right->size()) {
      throw InputError(args.left_path + " is " + SizeText(left->size()) + " but " +
                       args.right_path + " is " + SizeText(right->size()) +
                       ": the two views must have the same size");
    }
    if (left->type() != right->type()) {
      throw InputError(args.left_path + " is " + TypeText(*left) + " but " + args.right_path +
                       " is " + TypeText(*right) + ": the two views must be of the same kind");
    }
    if (left->size() != rig.image_size) {
      throw InputError(args.left_path + " is " + SizeText(left->size()) + " but " + args.rig_path +
                       " is calibrated for " + SizeText(rig.image_size) + " images");
    }
    return;
  }
  const cv::Mat frame = ReadImage(args.sbs_path);
  try {
    SplitSideBySide(frame, left, right);
  } catch (const InputError& e) {
    throw InputError(args.sbs_path + ": " + e.what());
  }
  if (left->size() != rig.image_size) {
    throw InputError(args.sbs_path + " is " + SizeText(frame.size()) + ", two views of " +
                     SizeText(left->size()) + ", but " + args.rig_path + " is calibrated for " +
                     SizeText(rig.image_size) + " images");
  }
}

StereoInputPaths ParseStereoInputPaths(const ArgParser& parser) {
  StereoInputPaths paths;
  paths.rig_path = parser.Get("rig");
  const bool pair = parser.Has("left") || parser.Has("right");
  if (pair && parser.Has("sbs")) throw UsageError("give either --left and --right or --sbs");
  if (!pair && !parser.Has("sbs")) throw UsageError("give --left and --right, or --sbs");
  if (pair) {
    if (!parser.Has("left") || !parser.Has("right")) {
      throw UsageError("--left and --right go together");
    }
    paths.left_path = parser.Get("left");
    paths.right_path = parser.Get("right");
  } else {
    paths.sbs_path = parser.Get("sbs");
  }
  return paths;
}

std::string ParseSequencePath(const ArgParser& parser) {
  if (!parser.Has("sequence")) return "";
  if (parser.Has("left") || parser.Has("right") || parser.Has("sbs")) {
    throw UsageError("give --sequence, or --left and --right, or --sbs");
  }
  if (parser.Has("overlay")) throw UsageError("--overlay is for one frame, not a --sequence");
  return parser.Get("sequence");
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw InputError(path + ": cannot write");
}

cv::Mat OverlayBackground(const cv::Mat& rectified_left) {
  cv::Mat picture;
  double lo = 0, hi = 0;
  cv::minMaxLoc(rectified_left.reshape(1), &lo, &hi);
  rectified_left.convertTo(picture, CV_8U, EightBitScale(hi));
  if (picture.channels() == 1) cv::cvtColor(picture, picture, cv::COLOR_GRAY2BGR);
  if (picture.channels() == 4) cv::cvtColor(picture, picture, cv::COLOR_BGRA2BGR);
  return picture;
}

void WriteImage(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw InputError(path + ": cannot write the image");
}

}  // namespace pallet::apps
