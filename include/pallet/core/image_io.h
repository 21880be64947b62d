#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace pallet {

// Reads an image file as it is stored (grey or colour, 8 or 16 bit). Throws InputError naming
// the file when it is missing, unreadable or not an image.
cv::Mat ReadImage(const std::string& path);

// Splits a side-by-side frame (as a ZED sends it over USB: left half, right half) into its two
// views. Throws InputError when the width is odd or the frame is empty.
void SplitSideBySide(const cv::Mat& frame, cv::Mat* left, cv::Mat* right);

// A single-channel CV_32F image of the grey values (in the input's own units) from grey or colour
// (BGR/BGRA) input of 8 or 16 bits. Throws InputError for other types or an empty image.
cv::Mat ToGreyFloat(const cv::Mat& image);
// The same into `*grey`, which keeps its buffer where it has the image's size and CV_32F (a view
// into a larger image is written in place).
void ToGreyFloat(const cv::Mat& image, cv::Mat* grey);

}  // namespace pallet
