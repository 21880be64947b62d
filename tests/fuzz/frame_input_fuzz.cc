// The program's frame input (src/apps/frame_input.cc): fuzzed bytes written as image files and
// read back as a pair or a side-by-side frame (ReadStereoInput: ReadImage, the split, the checks
// against each other and the rig), and a fuzzed --expect-mm value (ParseExpectMm). Bad files
// must come back as InputError, a bad value as UsageError.
//
// The input: the files and the flags (side-by-side, a rig that does not fit) as
// tests/fuzz/frame_files.h lays them out, then the --expect-mm text and its length (u8).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "frame_files.h"
#include "frame_input.h"
#include "pallet/core/error.h"

namespace {

namespace fs = std::filesystem;

// The files of one input, in a folder of this process.
std::string PathOf(const std::string& name) {
  static const fs::path folder = [] {
    fs::path path = fs::temp_directory_path() /
                    ("pallet_frame_input_fuzz_" + std::to_string(static_cast<long>(getpid())));
    fs::create_directories(path);
    return path;
  }();
  return (folder / name).string();
}

std::string Write(const std::string& name, const std::vector<uint8_t>& bytes) {
  const std::string path = PathOf(name);
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file.write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  return path;
}

// The size of the left view the files decode to, for a rig that fits them.
cv::Size LeftViewSize(const std::vector<uint8_t>& bytes, bool side_by_side) {
  if (bytes.empty()) return cv::Size();
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    return cv::Size();
  }
  return cv::Size(side_by_side ? image.cols / 2 : image.cols, image.rows);
}

}  // namespace

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size,
                                          unsigned int seed) {
  return pallet::fuzz::MutateFrameInput(data, size, max_size, seed);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider input(data, size);
  const pallet::fuzz::FrameFiles files = pallet::fuzz::ConsumeFrameFiles(input);
  const bool side_by_side = (files.flags & pallet::fuzz::kSideBySide) != 0;
  const std::string expect_mm = input.ConsumeBytesAsString(input.ConsumeIntegral<uint8_t>());

  try {
    const Eigen::Vector3d expected = pallet::apps::ParseExpectMm(expect_mm);
    static_cast<void>(expected);
  } catch (const pallet::apps::UsageError&) {
  }

  cv::Size rig_size = LeftViewSize(files.first, side_by_side);
  if ((files.flags & pallet::fuzz::kRigMismatch) || rig_size.area() == 0) {
    rig_size =
        cv::Size(input.ConsumeIntegralInRange(1, 2208), input.ConsumeIntegralInRange(1, 1242));
  }
  const pallet::StereoRig rig =
      pallet::MakeRectifiedRig(rig_size, 700.0 / 1280.0 * rig_size.width, 0.12);
  pallet::apps::StereoInputPaths paths;
  paths.rig_path = "rig.yaml";
  if (side_by_side) {
    paths.sbs_path = Write("frame", files.first);
  } else {
    paths.left_path = Write("left", files.first);
    paths.right_path = Write("right", files.second);
  }
  cv::Mat left, right;
  try {
    pallet::apps::ReadStereoInput(paths, rig, &left, &right);
  } catch (const pallet::InputError&) {
  }
  return 0;
}
