#pragma once

// How grey levels of deeper images reach the 8-bit scale on which every threshold in grey levels
// is given, and how pictures are stretched to 8 bits: one home for both.
#include <opencv2/core.hpp>

namespace pallet {

// The factor that takes grey levels whose largest (over the part of the image read) is
// `max_grey` to the 8-bit scale: 1 for 8-bit levels, otherwise 255 / max_grey (the brightest
// pixel read becomes 255). The depth stage, the refinement, the pocket probe and the beam read
// their grey-level thresholds on this scale.
inline double EightBitScale(double max_grey) { return max_grey > 255.5 ? 255.0 / max_grey : 1.0; }

// The full scale of an image of OpenCV depth `depth` whose largest level is `max_grey`: 255 for 8
// bit; for 16 bit, the smallest 2^n - 1 (n = 10 ... 16) that holds max_grey, as a 10-, 12- or
// 14-bit sensor's levels arrive in 16-bit words; `declared_full_scale` instead where it is more
// than 0 (StereoOptions::input_full_scale_grey: the guess takes a dim 12-bit frame for a 10-bit
// one's). The exposure check needs it (how bright "saturated" is and what a window's mean is on
// the 8-bit scale): the window's own maximum would make every window look saturated.
inline double FullScale(int depth, double max_grey, double declared_full_scale) {
  if (depth != CV_16U) return 255.0;
  if (declared_full_scale > 0.0) return declared_full_scale;
  for (int bits = 10; bits <= 16; ++bits) {
    if (max_grey <= (1 << bits) - 1) return (1 << bits) - 1;
  }
  return 65535.0;
}

// For pictures: `image` with [lo, hi] stretched over 0 ... 255, CV_8U (unscaled when hi <= lo).
inline cv::Mat StretchToEightBit(const cv::Mat& image, double lo, double hi) {
  cv::Mat out;
  image.convertTo(out, CV_8U, hi > lo ? 255.0 / (hi - lo) : 1.0,
                  hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
  return out;
}

}  // namespace pallet
