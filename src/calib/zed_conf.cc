#include "pallet/calib/zed_conf.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "pallet/core/error.h"

// How a ZED factory calibration maps to OpenCV's stereo model
// ------------------------------------------------------------
// OpenCV (and StereoRig) describe the pair by R, T with x_right = R * x_left + T, as
// cv::stereoCalibrate returns them; a right camera 120 mm to the right has T = (-0.12, 0, 0).
// The ZED file stores [STEREO] Baseline as a positive distance in mm, TY/TZ in mm and the
// rotation as a Rodrigues vector (RX, CV, RZ) in radians (CV is the component about y).
//
// We import it as  T = (-Baseline, TY, TZ) / 1000  and  R = Rodrigues(RX, CV, RZ),
// i.e. only the sign of the x component changes. The evidence:
//  - Stereolabs' own OpenCV calibration tool (github.com/stereolabs/zed-opencv-calibration,
//    stereo_calibration/include/opencv_calibration.hpp, StereoCalib::setFrom) turns the SDK's
//    stereo_transform, which is what the .conf file holds, into OpenCV R, T exactly so:
//    T = (-tx, ty, tz), since "the zed configuration file store the absolute value of the Tx
//    part", R = Rodrigues(rotation vector) unchanged; its output then goes through
//    cv::stereoCalibrate / stereoRectify in OpenCV's convention.
//  - Stereolabs' Python sample (zed-opencv-native, python/zed_opencv_native.py,
//    init_calibration) does the same before cv2.stereoRectify: T = (-Baseline, TY_xx, TZ_xx),
//    R = Rodrigues(RX_xx, CV_xx, RZ_xx).
//  - The older C++ samples (zed-opencv-native and zed-open-capture calibration.hpp) pass
//    +Baseline straight to cv::stereoRectify, which then rectifies as if the right camera
//    were on the left; zed-opencv-native issue #3 reports bad rectified images with it and
//    fixes them by inverting R and T. RTAB-Map's ZED Open Capture driver negates all of T (a
//    FIXME there asks whether R needs the same). We follow the calibration tool: it is
//    Stereolabs' newest code and writes files the ZED SDK loads back
//    (InitParameters::optional_opencv_calibration_file), so its mapping is the SDK's.
// tests/calib/zed_conf_test.cc pins this mapping. On a real camera a wrong sign shows in the
// rectified pair: RX or RZ as a vertical offset between matched features (about f * 2 * RX,
// ~3 px at HD for 0.002 rad), CV as a constant disparity offset, i.e. a depth bias.

namespace pallet {
namespace {

struct ZedResolution {
  const char* name;  // the section suffix: LEFT_CAM_<name>
  int width;
  int height;
};

constexpr ZedResolution kZedResolutions[] = {
    {"2K", 2208, 1242},
    {"FHD", 1920, 1080},
    {"HD", 1280, 720},
    {"VGA", 672, 376},
};

std::string Lower(std::string_view text) {
  std::string lower(text);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return lower;
}

std::string_view Trim(std::string_view text) {
  const auto is_space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  while (!text.empty() && is_space(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_space(text.back())) text.remove_suffix(1);
  return text;
}

// Cuts a trailing "# ..." or "; ..." comment; numbers and names never contain either.
std::string_view StripComment(std::string_view text) {
  const size_t comment = text.find_first_of("#;");
  return Trim(comment == std::string_view::npos ? text : text.substr(0, comment));
}

// The INI text of a .conf file: sections and keys are case-insensitive; a key repeated in a
// section keeps its last value, as the ZED SDK's reader does.
class ConfFile {
 public:
  ConfFile(const std::string& text, const std::string& source) : source_(source) {
    std::istringstream lines(text);
    std::string line;
    std::string section;
    int line_number = 0;
    while (std::getline(lines, line)) {
      ++line_number;
      std::string_view view(line);
      if (line_number == 1 && view.substr(0, 3) == "\xEF\xBB\xBF") view.remove_prefix(3);
      view = Trim(view);  // also drops the '\r' of CRLF line endings
      if (view.empty() || view.front() == '#' || view.front() == ';') continue;
      if (view.front() == '[') {
        const size_t close = view.find(']');
        if (close == std::string_view::npos || !StripComment(view.substr(close + 1)).empty()) {
          Fail(line_number, "expected '[SECTION]', got '" + std::string(view) + "'");
        }
        section = Lower(Trim(view.substr(1, close - 1)));
        sections_[section];
        continue;
      }
      const size_t equals = view.find('=');
      if (equals == std::string_view::npos) {
        Fail(line_number, "expected 'key = value' or '[SECTION]', got '" + std::string(view) + "'");
      }
      const std::string key = Lower(Trim(view.substr(0, equals)));
      if (key.empty()) {
        Fail(line_number, "a line has a value but no key: '" + std::string(view) + "'");
      }
      sections_[section][key] =
          Entry{std::string(StripComment(view.substr(equals + 1))), line_number};
    }
  }

  bool HasSection(const std::string& section) const { return sections_.count(Lower(section)) > 0; }

  // The value of `key` in `section`, or nullopt when absent. Names are given in the file's
  // usual spelling ("STEREO", "Baseline") and matched case-insensitively.
  std::optional<double> FindNumber(const std::string& section, const std::string& key) const {
    const auto section_it = sections_.find(Lower(section));
    if (section_it == sections_.end()) return std::nullopt;
    const auto key_it = section_it->second.find(Lower(key));
    if (key_it == section_it->second.end()) return std::nullopt;
    return Parse(section, key, key_it->second);
  }

  double Number(const std::string& section, const std::string& key) const {
    if (!HasSection(section)) Fail("section [" + section + "] is missing");
    const std::optional<double> value = FindNumber(section, key);
    if (!value) Fail("[" + section + "] key '" + key + "' is missing");
    return *value;
  }

  // The first of `keys` that is present, else `fallback`.
  double NumberOr(const std::string& section, const std::vector<std::string>& keys,
                  double fallback) const {
    for (const std::string& key : keys) {
      if (const std::optional<double> value = FindNumber(section, key)) return *value;
    }
    return fallback;
  }

  [[noreturn]] void Fail(const std::string& what) const { throw InputError(source_ + ": " + what); }

 private:
  struct Entry {
    std::string value;
    int line = 0;
  };

  [[noreturn]] void Fail(int line, const std::string& what) const {
    throw InputError(source_ + ":" + std::to_string(line) + ": " + what);
  }

  double Parse(const std::string& section, const std::string& key, const Entry& entry) const {
    std::string_view text = entry.value;
    if (!text.empty() && text.front() == '+') text.remove_prefix(1);
    double value = 0.0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    const std::string where = "[" + section + "] key '" + key + "'";
    if (text.empty() || error != std::errc() || end != text.data() + text.size()) {
      Fail(entry.line, where + ": expected a number, got '" + entry.value + "'");
    }
    if (!std::isfinite(value)) Fail(entry.line, where + " holds a non-finite number");
    return value;
  }

  std::string source_;
  std::map<std::string, std::map<std::string, Entry>> sections_;
};

std::string Describe(const ZedResolution& resolution) {
  return std::string(resolution.name) + " " + std::to_string(resolution.width) + "x" +
         std::to_string(resolution.height);
}

// "HD 1280x720, FHD 1920x1080": the resolutions with both camera sections in the file.
std::string AvailableResolutions(const ConfFile& conf) {
  std::string list;
  for (const ZedResolution& resolution : kZedResolutions) {
    const std::string name = resolution.name;
    if (conf.HasSection("LEFT_CAM_" + name) && conf.HasSection("RIGHT_CAM_" + name)) {
      list += (list.empty() ? "" : ", ") + Describe(resolution);
    }
  }
  return list.empty() ? "none" : list;
}

// fx fy cx cy k1 k2 are required; p1 p2 k3 default to 0.
CameraIntrinsics ReadCamera(const ConfFile& conf, const std::string& section) {
  // One key at a time, so a file missing several reports the first in a fixed order.
  const double fx = conf.Number(section, "fx");
  const double fy = conf.Number(section, "fy");
  const double cx = conf.Number(section, "cx");
  const double cy = conf.Number(section, "cy");
  const double k1 = conf.Number(section, "k1");
  const double k2 = conf.Number(section, "k2");
  const double p1 = conf.NumberOr(section, {"p1"}, 0.0);
  const double p2 = conf.NumberOr(section, {"p2"}, 0.0);
  const double k3 = conf.NumberOr(section, {"k3"}, 0.0);
  CameraIntrinsics camera;
  camera.K = cv::Matx33d(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
  camera.distortion = {k1, k2, p1, p2, k3};
  return camera;
}

}  // namespace

StereoRig ParseZedConf(const std::string& text, cv::Size image_size,
                       const std::string& source_name) {
  const ConfFile conf(text, source_name);
  const ZedResolution* resolution = nullptr;
  for (const ZedResolution& candidate : kZedResolutions) {
    if (candidate.width == image_size.width) resolution = &candidate;
  }
  const std::string requested =
      std::to_string(image_size.width) + "x" + std::to_string(image_size.height);
  if (resolution == nullptr) {
    conf.Fail("no ZED resolution is " + std::to_string(image_size.width) +
              " pixels wide (asked for " + requested +
              "); the file holds: " + AvailableResolutions(conf));
  }
  if (resolution->height != image_size.height) {
    conf.Fail("the ZED resolution " + std::to_string(image_size.width) + " pixels wide is " +
              Describe(*resolution) + ", not " + requested +
              "; the file holds: " + AvailableResolutions(conf));
  }
  const std::string name = resolution->name;
  for (const char* side : {"LEFT_CAM_", "RIGHT_CAM_"}) {
    const std::string section = side + name;
    if (!conf.HasSection(section)) {
      conf.Fail("section [" + section + "] for " + Describe(*resolution) +
                " is missing; the file holds: " + AvailableResolutions(conf));
    }
  }

  StereoRig rig;
  rig.image_size = image_size;
  rig.left = ReadCamera(conf, "LEFT_CAM_" + name);
  rig.right = ReadCamera(conf, "RIGHT_CAM_" + name);

  // See the comment at the top of this file for the signs. TY/TZ and the rotation are
  // resolution-specific (TY_HD) where the file has them, else generic (TY), else 0, as the
  // ZED SDK's readers default them.
  const std::string stereo = "STEREO";
  const double baseline_mm = conf.Number(stereo, "Baseline");
  if (!(baseline_mm > 0.0)) {
    std::ostringstream value;
    value << baseline_mm;
    conf.Fail("[STEREO] key 'Baseline' must be a positive distance in mm, got " + value.str());
  }
  const double ty_mm = conf.NumberOr(stereo, {"TY_" + name, "TY"}, 0.0);
  const double tz_mm = conf.NumberOr(stereo, {"TZ_" + name, "TZ"}, 0.0);
  const double rx = conf.NumberOr(stereo, {"RX_" + name, "RX"}, 0.0);
  const double ry = conf.NumberOr(stereo, {"CV_" + name, "CV"}, 0.0);
  const double rz = conf.NumberOr(stereo, {"RZ_" + name, "RZ"}, 0.0);
  const cv::Vec3d rotation_vector(rx, ry, rz);
  cv::Rodrigues(rotation_vector, rig.R);
  rig.T = cv::Vec3d(-baseline_mm, ty_mm, tz_mm) * 1e-3;

  try {
    rig.Check();
  } catch (const std::invalid_argument& e) {
    conf.Fail("the " + Describe(*resolution) + " calibration cannot be used: " + e.what());
  }
  return rig;
}

std::string ZedConfText(const StereoRig& rig, int serial_number) {
  const ZedResolution* resolution = nullptr;
  for (const ZedResolution& candidate : kZedResolutions) {
    if (candidate.width == rig.image_size.width && candidate.height == rig.image_size.height) {
      resolution = &candidate;
    }
  }
  const std::string size =
      std::to_string(rig.image_size.width) + "x" + std::to_string(rig.image_size.height);
  if (resolution == nullptr) throw InputError("a ZED .conf: " + size + " is not a ZED resolution");
  std::ostringstream out;
  out.precision(12);
  const std::string name = resolution->name;
  for (const auto& [section, camera] :
       {std::pair<std::string, const CameraIntrinsics*>{"LEFT_CAM_", &rig.left},
        std::pair<std::string, const CameraIntrinsics*>{"RIGHT_CAM_", &rig.right}}) {
    const cv::Matx33d& K = camera->K;
    if (K(0, 1) != 0.0 || K(1, 0) != 0.0 || K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0) {
      throw InputError("a ZED .conf: the camera matrix must be fx, fy, cx, cy without skew");
    }
    if (camera->distortion.size() > 5) {
      throw InputError("a ZED .conf holds k1 k2 p1 p2 k3, not " +
                       std::to_string(camera->distortion.size()) + " distortion coefficients");
    }
    std::vector<double> d = camera->distortion;
    d.resize(5, 0.0);
    out << "[" << section << name << "]\n"
        << "fx=" << K(0, 0) << "\nfy=" << K(1, 1) << "\ncx=" << K(0, 2) << "\ncy=" << K(1, 2)
        << "\nk1=" << d[0] << "\nk2=" << d[1] << "\np1=" << d[2] << "\np2=" << d[3]
        << "\nk3=" << d[4] << "\n\n";
  }
  // The signs as ParseZedConf reads them: T = (-Baseline, TY, TZ) mm, R = Rodrigues(RX, CV, RZ).
  cv::Vec3d rotation_vector;
  cv::Rodrigues(rig.R, rotation_vector);
  out << "[STEREO]\nBaseline=" << -rig.T[0] * 1e3 << "\nTY_" << name << "=" << rig.T[1] * 1e3
      << "\nTZ_" << name << "=" << rig.T[2] * 1e3 << "\nRX_" << name << "=" << rotation_vector[0]
      << "\nCV_" << name << "=" << rotation_vector[1] << "\nRZ_" << name << "="
      << rotation_vector[2] << "\n\n[MISC]\nSensor_ID=0\nSerial=" << serial_number << "\n";
  return out.str();
}

StereoRig ImportZedConf(const std::string& path, cv::Size image_size) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    throw InputError(
        path + ": " +
        (std::filesystem::exists(path, error) ? "is not a regular file" : "no such file"));
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path + ": cannot be opened for reading");
  std::ostringstream text;
  text << file.rdbuf();
  return ParseZedConf(text.str(), image_size, path);
}

}  // namespace pallet
