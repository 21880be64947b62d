// The depth stage's speckle filter against OpenCV's cv::filterSpeckles run on the same
// disparities in 1/16 px: it must remove exactly the same pixels.
#include "../../src/stereo/speckle_filter.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace pallet {
namespace {

struct Map {
  cv::Mat disparity;  // CV_32F, NaN where invalid
  cv::Mat valid;      // CV_8U, 0 or 255
};

// Slanted disparity planes in vertical bands (a depth step between bands), with Gaussian noise of
// noise_px and a share `holes` of invalid pixels, scattered and in small blocks.
Map MakeMap(cv::Size size, double noise_px, double holes, uint32_t seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Map map{cv::Mat(size, CV_32F), cv::Mat(size, CV_8U)};
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      const int band = x / 37;
      const double d = 20.0 + 3.0 * band + 0.004 * x * (band % 2 ? 1 : -1) + 0.003 * y;
      const bool hole = uniform(random) < holes || ((x / 5 + y / 4 + band) % 11 == 0);
      map.valid.at<uint8_t>(y, x) = hole ? 0 : 255;
      map.disparity.at<float>(y, x) =
          hole ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(d + noise(random));
    }
  }
  return map;
}

// Which pixels each filter removes (255 where a valid pixel is removed).
cv::Mat RemovedByOpenCv(const Map& map, int max_pixels, int range_sixteenths) {
  cv::Mat fixed;
  map.disparity.convertTo(fixed, CV_16S, 16.0);
  fixed.setTo(-1, map.valid == 0);
  cv::filterSpeckles(fixed, -1, max_pixels, range_sixteenths);
  return (fixed == -1) & (map.valid != 0);
}

cv::Mat RemovedByOurs(const Map& map, int max_pixels, int range_sixteenths) {
  cv::Mat keep(map.valid.size(), CV_8U, cv::Scalar(255));
  detail::LabelSpeckles(map.disparity, map.valid, max_pixels, range_sixteenths, &keep);
  EXPECT_EQ(cv::countNonZero((keep == 0) & (map.valid == 0)), 0) << "an invalid pixel was touched";
  return (keep == 0) & (map.valid != 0);
}

void ExpectSameAsOpenCv(const Map& map, int max_pixels, int range_sixteenths,
                        bool expect_some_removed = true) {
  const cv::Mat expected = RemovedByOpenCv(map, max_pixels, range_sixteenths);
  const cv::Mat ours = RemovedByOurs(map, max_pixels, range_sixteenths);
  EXPECT_EQ(cv::countNonZero(expected != ours), 0)
      << "OpenCV removes " << cv::countNonZero(expected) << ", ours " << cv::countNonZero(ours);
  const int valid = cv::countNonZero(map.valid);
  if (expect_some_removed) {
    // Not a vacuous comparison: some regions go, others stay.
    EXPECT_GT(cv::countNonZero(expected), valid / 100);
    EXPECT_LT(cv::countNonZero(expected), valid);
  }
}

TEST(SpeckleFilter, RemovesWhatOpenCvRemovesOnFragmentedMaps) {
  // Noise of 0.05 px against a range of 1/16 px: most neighbours part, regions of every size.
  for (uint32_t seed = 1; seed <= 4; ++seed) {
    ExpectSameAsOpenCv(MakeMap({317, 143}, 0.05, 0.15, seed), 150, 1);
  }
}

TEST(SpeckleFilter, RemovesWhatOpenCvRemovesWithOtherSettings) {
  ExpectSameAsOpenCv(MakeMap({250, 90}, 0.04, 0.05, 7), 40, 1);
  ExpectSameAsOpenCv(MakeMap({250, 90}, 0.3, 0.25, 8), 150, 16);  // 1 px
  ExpectSameAsOpenCv(MakeMap({250, 90}, 0.15, 0.1, 9), 300, 4);
}

TEST(SpeckleFilter, HandlesThinAndEmptyMaps) {
  ExpectSameAsOpenCv(MakeMap({1, 200}, 0.05, 0.1, 3), 5, 1, false);
  ExpectSameAsOpenCv(MakeMap({200, 1}, 0.05, 0.1, 4), 5, 1, false);
  Map none = MakeMap({64, 32}, 0.05, 0.1, 5);
  none.valid.setTo(0);
  none.disparity.setTo(std::numeric_limits<float>::quiet_NaN());
  ExpectSameAsOpenCv(none, 150, 1, false);
  // A region of one pixel is larger than 0: nothing removed.
  const Map map = MakeMap({64, 32}, 0.05, 0.1, 6);
  EXPECT_EQ(cv::countNonZero(RemovedByOurs(map, 0, 1)), 0);
}

TEST(SpeckleFilter, ASmoothSurfaceStaysAndIsolatedPixelsGo) {
  Map map = MakeMap({120, 80}, 0.0, 0.0, 1);
  map.valid.setTo(255);
  for (int y = 0; y < map.disparity.rows; ++y) {
    for (int x = 0; x < map.disparity.cols; ++x) {
      map.disparity.at<float>(y, x) = 30.0f + 0.01f * static_cast<float>(x);
    }
  }
  // Single pixels 2 px off the surface are regions of one pixel each.
  for (int i = 0; i < 10; ++i) map.disparity.at<float>(10 + 6 * i, 15 + 9 * i) += 2.0f;
  const cv::Mat removed = RemovedByOurs(map, 150, 1);
  EXPECT_EQ(cv::countNonZero(removed), 10);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(removed.at<uint8_t>(10 + 6 * i, 15 + 9 * i), 255);
}

}  // namespace
}  // namespace pallet
