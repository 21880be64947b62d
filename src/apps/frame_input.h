#pragma once

// What the subcommands that take a stereo frame share: the usage error, --expect-mm, reading a
// pair or a side-by-side frame checked against the rig, writing an image.
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "args.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/model/eur_pallet.h"

namespace pallet::apps {

// "X,Y,Z" in millimetres to metres; three finite numbers or a UsageError.
Eigen::Vector3d ParseExpectMm(const std::string& text);
// The same for another option: `option` ("--volume-mm") and the numbers' names ("W,H,D") for the
// message.
Eigen::Vector3d ParseMillimetres3(const std::string& text, const std::string& option,
                                  const std::string& names);

// --side (default short) and --expect-mm of a frame command; UsageError for bad values.
struct FrameExpectation {
  PalletSide side = PalletSide::kShort;
  bool has_expected = false;
  Eigen::Vector3d expected_m = Eigen::Vector3d::Zero();
};
FrameExpectation ParseFrameExpectation(const ArgParser& parser);

std::string SizeText(cv::Size size);
// "8-bit grey", "16-bit colour", ...
std::string TypeText(const cv::Mat& image);

struct StereoInputPaths {
  std::string left_path;
  std::string right_path;
  std::string sbs_path;  // used when not empty
  std::string rig_path;  // for the messages
};

// The images of the pair (or the two halves of the side-by-side frame), checked against each
// other and against the rig; InputError messages name the files.
void ReadStereoInput(const StereoInputPaths& paths, const StereoRig& rig, cv::Mat* left,
                     cv::Mat* right);

// --rig and the frame of a one-frame command: --left and --right, or --sbs (UsageError for
// neither, both, or half a pair).
StereoInputPaths ParseStereoInputPaths(const ArgParser& parser);

// --sequence of a frame command ("" without it); UsageError when --left, --right or --sbs is
// given too, or --overlay (a picture is of one frame).
std::string ParseSequencePath(const ArgParser& parser);

// Writes an image; InputError when it cannot.
void WriteImage(const std::string& path, const cv::Mat& image);
// Writes a text file (a JSON result); InputError when it cannot.
void WriteText(const std::string& path, const std::string& text);

// The background of an overlay picture: the rectified left image (grey or colour, 8 or 16 bit)
// as 8-bit BGR, deeper images scaled by their maximum as the depth stage scales them.
cv::Mat OverlayBackground(const cv::Mat& rectified_left);

}  // namespace pallet::apps
