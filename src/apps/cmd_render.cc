// pallet render SCENE.yaml --out DIR [--seed N] [--frames N]
// pallet render SCENE.yaml --video DIR [--seed N] [--frames N] [--fps F] [--codec ffv1|yuv|mjpg]
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "args.h"
#include "commands.h"
#include "pallet/calib/zed_conf.h"
#include "pallet/core/error.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet::apps {
namespace {

std::string PalletSummary(const RenderedFrame& frame) {
  if (!frame.pallet_present) return "no pallet";
  const Eigen::Vector3d t = frame.camera_from_pallet.translation() * 1000.0;
  const YawPitchRoll angles = YawPitchRollFromRotation(frame.camera_from_pallet.linear());
  char text[256];
  std::snprintf(text, sizeof(text),
                "%s side at x %.1f y %.1f z %.1f mm, yaw %.2f pitch %.2f roll %.2f deg",
                ToString(frame.side), t.x(), t.y(), t.z(), angles.yaw_deg + 0.0,
                angles.pitch_deg + 0.0, angles.roll_deg + 0.0);
  std::string summary = text;
  for (int p = 0; p < 2; ++p) {
    const Eigen::Vector3d c = frame.pockets[p].center_in_camera * 1000.0;
    std::snprintf(text, sizeof(text), "; %s pocket at (%.1f, %.1f, %.1f) mm%s",
                  p == 0 ? "left" : "right", c.x(), c.y(), c.z(),
                  frame.pockets[p].blocked ? " (blocked)" : "");
    summary += text;
  }
  return summary;
}

const char kUsage[] =
    "usage: pallet render SCENE.yaml --out DIR [--seed N] [--frames N]\n"
    "       pallet render SCENE.yaml --video DIR [--seed N] [--frames N] [--fps F]\n"
    "                                [--codec ffv1|yuv|mjpg]\n"
    "  --out    one folder per frame (left.png, right.png, rig.yaml and the truth)\n"
    "  --video  a recording of the still scene as a camera gives it: DIR/video.avi (the two\n"
    "           views side by side, in colour, raw when the scene is raw_distorted; FFV1\n"
    "           lossless (slow to decode), yuv: uncompressed YUV 4:2:0 frames as a UVC camera\n"
    "           gives them (cheap to decode; chroma subsampled), or MJPG), DIR/rig.yaml,\n"
    "           DIR/SN<serial>.conf when the rig has a ZED\n"
    "           resolution, DIR/truth.jsonl (one truth line per frame)\n";

// A grey render as a colour frame: tinted with a warm wood colour whose BT.601 luma is 1, so
// that OpenCV's BGR-to-grey conversion gives the rendered grey back (within rounding; the
// brightest pixels clip in red). The renderer has no spectral model: the colour carries no
// information, but the frame has a colour camera's size and layout.
cv::Mat TintedColour(const cv::Mat& grey8) {
  const double b = 0.78, g = 1.0, r = 1.12;
  const double luma = 0.114 * b + 0.587 * g + 0.299 * r;
  cv::Mat colour;
  cv::cvtColor(grey8, colour, cv::COLOR_GRAY2BGR);
  colour.convertTo(colour, CV_32FC3);
  cv::multiply(colour, cv::Scalar(b / luma, g / luma, r / luma), colour);
  colour.convertTo(colour, CV_8UC3);
  return colour;
}

int RenderVideo(const Scene& scene, const std::string& directory, int seed, int frames, int fps,
                const std::string& codec) {
  std::filesystem::create_directories(directory);
  const std::string video_path = directory + "/video.avi";
  const int fourcc = codec == "mjpg"  ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                     : codec == "yuv" ? cv::VideoWriter::fourcc('I', '4', '2', '0')
                                      : cv::VideoWriter::fourcc('F', 'F', 'V', '1');
  const cv::Size size(scene.rig.image_size.width * 2, scene.rig.image_size.height);
  cv::VideoWriter writer(video_path, fourcc, fps, size, true);
  if (!writer.isOpened()) {
    throw InputError(video_path + ": this OpenCV cannot write " + codec + " video");
  }
  WriteStereoRig(directory + "/rig.yaml", scene.rig);
  constexpr int kSerial = 10001234;
  try {
    const std::string conf = ZedConfText(scene.rig, kSerial);
    std::ofstream(directory + "/SN" + std::to_string(kSerial) + ".conf") << conf;
  } catch (const InputError&) {
    // Not a ZED rig: rig.yaml alone describes it.
  }
  std::ofstream truth(directory + "/truth.jsonl");
  constexpr int kChunk = 30;  // frames rendered at once (their views once per chunk)
  for (int first = 0; first < frames; first += kChunk) {
    const int count = std::min(kChunk, frames - first);
    const std::vector<uint64_t> seeds(count, static_cast<uint64_t>(seed));
    for (const RenderedFrame& frame : RenderStillFrames(scene, seeds, first)) {
      if (frame.left.type() != CV_8U) {
        throw InputError(scene.name + ": a video holds 8-bit frames; the scene's sensor gives " +
                         std::to_string(frame.left.elemSize1() * 8) + "-bit ones");
      }
      cv::Mat sbs;
      cv::hconcat(TintedColour(frame.left), TintedColour(frame.right), sbs);
      writer.write(sbs);
      std::string line = TruthJson(frame);
      for (char& c : line) {
        if (c == '\n') c = ' ';
      }
      truth << line << "\n";
    }
  }
  writer.release();
  if (!truth) throw InputError(directory + "/truth.jsonl: cannot write");
  std::cout << video_path << ": " << scene.name << ", " << frames << " frames of " << size.width
            << "x" << size.height << " at " << fps << " Hz (" << codec << ")\n";
  return 0;
}

}  // namespace

int RunRender(const Args& args) {
  std::string scene_path, out, video, codec;
  int seed = 0, frames = 1, fps = 30;
  try {
    const ArgParser parser(args, {"out", "video", "seed", "frames", "fps", "codec"});
    if (parser.Positional().size() != 1) {
      throw std::invalid_argument("expected exactly one scene file");
    }
    scene_path = parser.Positional()[0];
    if (parser.Has("out") == parser.Has("video")) {
      throw std::invalid_argument("give one of --out DIR and --video DIR");
    }
    out = parser.Get("out", "");
    video = parser.Get("video", "");
    fps = parser.GetInt("fps", 30);
    codec = parser.Get("codec", "ffv1");
    if (fps < 1 || fps > 120) throw std::invalid_argument("--fps must be between 1 and 120");
    if (codec != "ffv1" && codec != "mjpg" && codec != "yuv") {
      throw std::invalid_argument("--codec must be ffv1, yuv or mjpg, got '" + codec + "'");
    }
    if (video.empty() && (parser.Has("fps") || parser.Has("codec"))) {
      throw std::invalid_argument("--fps and --codec go with --video");
    }
    seed = parser.GetInt("seed", 0);
    frames = parser.GetInt("frames", 1);
    if (seed < 0) throw std::invalid_argument("--seed must not be negative");
    if (frames < 1 || frames > 100000)
      throw std::invalid_argument("--frames must be between 1 and 100000");
  } catch (const std::invalid_argument& e) {
    std::cerr << "pallet render: " << e.what() << "\n" << kUsage;
    return 2;
  }
  try {
    const Scene scene = LoadScene(scene_path);
    if (!video.empty()) return RenderVideo(scene, video, seed, frames, fps, codec);
    for (int i = 0; i < frames; ++i) {
      const RenderedFrame frame = RenderStereoFrame(scene, static_cast<uint64_t>(seed), i);
      char name[16];
      std::snprintf(name, sizeof(name), "%06d", i);
      const std::string directory = frames == 1 ? out : out + "/" + name;
      WriteRenderedFrame(frame, directory);
      std::cout << directory << ": " << scene.name << ", " << frame.left.cols << "x"
                << frame.left.rows << ", " << PalletSummary(frame) << "\n";
    }
  } catch (const InputError& e) {
    std::cerr << "pallet render: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "pallet render: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace pallet::apps
