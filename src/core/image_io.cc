#include "pallet/core/image_io.h"

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pallet/core/error.h"

namespace pallet {
namespace {

std::string SizeText(const cv::Mat& image) {
  return std::to_string(image.cols) + "x" + std::to_string(image.rows);
}

// "8-bit", "16-bit", "32-bit float", ... for messages.
std::string DepthText(int depth) {
  switch (depth) {
    case CV_8U:
      return "8-bit unsigned";
    case CV_8S:
      return "8-bit signed";
    case CV_16U:
      return "16-bit unsigned";
    case CV_16S:
      return "16-bit signed";
    case CV_32S:
      return "32-bit integer";
    case CV_32F:
      return "32-bit float";
    case CV_64F:
      return "64-bit float";
    default:
      return "depth " + std::to_string(depth);
  }
}

}  // namespace

// The file is checked before OpenCV sees it (exists, is a regular file, can be opened, is not
// empty, has an image signature OpenCV can decode), so cv::imread is only called on files it
// can decode and prints nothing for the common mistakes.
cv::Mat ReadImage(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  if (!fs::exists(status)) throw InputError(path + ": no such file");
  if (fs::is_directory(status)) throw InputError(path + ": is a directory, not an image file");
  if (!fs::is_regular_file(status)) throw InputError(path + ": is not a regular file");
  if (!std::ifstream(path, std::ios::binary).is_open()) {
    throw InputError(path + ": cannot be opened for reading (no permission?)");
  }
  if (fs::file_size(path, error) == 0 && !error) throw InputError(path + ": the file is empty");

  cv::Mat image;
  try {
    if (!cv::haveImageReader(path)) {
      throw InputError(path + ": not an image file OpenCV can read (PNG, TIFF, JPEG, PNM, ...)");
    }
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot be decoded as an image: " + e.err);
  }
  if (image.empty()) throw InputError(path + ": cannot be decoded as an image (damaged file?)");
  return image;
}

// The two halves are views into `frame` (no pixels are copied): they share its data, so a
// caller that modifies one modifies `frame`; clone them to keep them past `frame`'s pixels.
void SplitSideBySide(const cv::Mat& frame, cv::Mat* left, cv::Mat* right) {
  if (left == nullptr || right == nullptr) {
    throw std::invalid_argument("SplitSideBySide needs two output images");
  }
  if (frame.empty()) throw InputError("side-by-side frame: the image is empty");
  if (frame.cols % 2 != 0) {
    throw InputError("side-by-side frame: the width " + std::to_string(frame.cols) +
                     " px is odd, so it cannot hold two views of equal width (" + SizeText(frame) +
                     ")");
  }
  const int half = frame.cols / 2;
  // Take both views before assigning, in case `left` or `right` is `frame` itself.
  const cv::Mat left_view = frame.colRange(0, half);
  const cv::Mat right_view = frame.colRange(half, frame.cols);
  *left = left_view;
  *right = right_view;
}

// Grey in the input's units: 8-bit input gives values in [0, 255], 16-bit in [0, 65535]. Colour
// is converted after the conversion to float, so no precision is lost to rounding.
void ToGreyFloat(const cv::Mat& image, cv::Mat* grey) {
  if (image.empty()) throw InputError("cannot convert an empty image to grey");
  const int depth = image.depth();
  const int channels = image.channels();
  if (depth != CV_8U && depth != CV_16U) {
    throw InputError("a " + DepthText(depth) + " image cannot be used: expected 8 or 16 bit " +
                     "unsigned grey, BGR or BGRA");
  }
  if (channels != 1 && channels != 3 && channels != 4) {
    throw InputError("an image with " + std::to_string(channels) +
                     " channels cannot be used: expected grey (1), BGR (3) or BGRA (4)");
  }
  if (channels == 1) {
    image.convertTo(*grey, CV_32F);
    return;
  }
  cv::Mat as_float;
  image.convertTo(as_float, CV_MAKETYPE(CV_32F, channels));
  cv::cvtColor(as_float, *grey, channels == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
}

cv::Mat ToGreyFloat(const cv::Mat& image) {
  cv::Mat grey;
  ToGreyFloat(image, &grey);
  return grey;
}

}  // namespace pallet
