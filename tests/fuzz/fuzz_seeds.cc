// Writes the seed inputs of localize_fuzz or frame_input_fuzz from rendered frames (folders that
// `pallet render` wrote: left.png, right.png, truth_depth.tiff; a folder whose name starts with
// "long" shows the long side), in the layout of tests/fuzz/frame_files.h:
//   fuzz_seeds localize|frame_input OUT_DIR FRAME_DIR...
// Each frame gives its pair as rendered (PNG), as PGM (no checksum: most mutations of it still
// decode, so they reach the localizer's later stages) and side by side; the first frame also
// gives 16-bit and colour PNG pairs and (for frame_input) a 32-bit float TIFF as the left view.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "frame_files.h"

namespace {

namespace fs = std::filesystem;
using pallet::fuzz::FrameFiles;

std::vector<uint8_t> Encode(const std::string& extension, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  if (!cv::imencode(extension, image, bytes)) {
    throw std::runtime_error("cannot encode an image as " + extension);
  }
  return bytes;
}

std::vector<uint8_t> ReadBytes(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(file), {});
}

void WriteSeed(const fs::path& path, const FrameFiles& files, const std::string& parameters) {
  std::ofstream(path, std::ios::binary) << pallet::fuzz::PackFrameFiles(files, parameters);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || (std::string(argv[1]) != "localize" && std::string(argv[1]) != "frame_input")) {
    std::cerr << "usage: fuzz_seeds localize|frame_input OUT_DIR FRAME_DIR...\n";
    return 2;
  }
  const bool localize = std::string(argv[1]) == "localize";
  const fs::path out = argv[2];
  for (int i = 3; i < argc; ++i) {
    const fs::path frames = argv[i];
    const std::string name = frames.filename().string();
    const bool long_side = name.rfind("long", 0) == 0;
    const cv::Mat left = cv::imread((frames / "left.png").string(), cv::IMREAD_UNCHANGED);
    const cv::Mat right = cv::imread((frames / "right.png").string(), cv::IMREAD_UNCHANGED);
    if (left.empty() || right.empty()) {
      std::cerr << "fuzz_seeds: no left.png and right.png in " << frames << "\n";
      return 1;
    }
    // frame_input's parameters: the --expect-mm text and its length.
    const std::string expect = long_side ? "0,0,1350" : "0,0,950";
    const std::string parameters =
        localize ? std::string() : expect + static_cast<char>(expect.size());
    const uint8_t side = long_side ? pallet::fuzz::kLongSide : 0;

    FrameFiles pair{side, ReadBytes(frames / "left.png"), ReadBytes(frames / "right.png")};
    WriteSeed(out / ("seed_" + name + "_png"), pair, parameters);
    cv::Mat side_by_side;
    cv::hconcat(left, right, side_by_side);
    WriteSeed(out / ("seed_" + name + "_sbs"),
              FrameFiles{static_cast<uint8_t>(side | pallet::fuzz::kSideBySide),
                         Encode(".png", side_by_side),
                         {}},
              parameters);
    WriteSeed(out / ("seed_" + name + "_pgm"),
              FrameFiles{side, Encode(".pgm", left), Encode(".pgm", right)}, parameters);
    if (i > 3) continue;
    cv::Mat left16, right16, left_bgr, right_bgr;
    left.convertTo(left16, CV_16U, 256.0);
    right.convertTo(right16, CV_16U, 256.0);
    WriteSeed(out / ("seed_" + name + "_16bit"),
              FrameFiles{side, Encode(".png", left16), Encode(".png", right16)}, parameters);
    cv::cvtColor(left, left_bgr, cv::COLOR_GRAY2BGR);
    cv::cvtColor(right, right_bgr, cv::COLOR_GRAY2BGR);
    WriteSeed(out / ("seed_" + name + "_colour"),
              FrameFiles{side, Encode(".png", left_bgr), Encode(".png", right_bgr)}, parameters);
    if (!localize) {
      WriteSeed(out / ("seed_" + name + "_tiff"),
                FrameFiles{side, ReadBytes(frames / "truth_depth.tiff"), pair.second}, parameters);
    }
  }
  return 0;
}
