#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "pallet/core/stereo_rig.h"

namespace pallet {

// Imports a ZED factory calibration (`SN<serial>.conf`, INI) for the resolution whose width is
// `image_size.width`: [LEFT_CAM_HD] and [RIGHT_CAM_HD] for 1280x720, _FHD for 1920x1080, _2K
// for 2208x1242 and _VGA for 672x376, each with fx fy cx cy k1 k2 [p1 p2 k3] (missing ones are
// 0), and [STEREO] with Baseline (mm), TY/TZ (mm, or TY_HD ...) and CV_HD RX_HD RZ_HD (a
// Rodrigues vector, radians). Keys and section names are case-insensitive. The result follows
// StereoRig's conventions (T in metres, x_right = R * x_left + T). Throws InputError naming the
// file, the section, the key and what is wrong.
StereoRig ImportZedConf(const std::string& path, cv::Size image_size);

// The same, from the text of a .conf file; `source_name` names it in error messages.
StereoRig ParseZedConf(const std::string& text, cv::Size image_size,
                       const std::string& source_name);

// The inverse: a ZED .conf text holding `rig` for its resolution (the camera sections of that
// resolution and [STEREO] with its suffixed keys), as a recording's SN.conf. Throws InputError
// when the rig's image size is not a ZED resolution, its distortion has more than the five
// coefficients a .conf holds, or its cameras' K are not fx, fy, cx, cy without skew.
std::string ZedConfText(const StereoRig& rig, int serial_number);

}  // namespace pallet
