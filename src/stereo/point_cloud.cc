#include "pallet/stereo/point_cloud.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "pallet/core/error.h"

#include "../core/vector_clones.h"

namespace pallet {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Appends `value` as 4 little-endian bytes, whatever the host's byte order.
void AppendFloatLE(float value, std::vector<char>* bytes) {
  uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof(bits));
  for (int i = 0; i < 4; ++i) bytes->push_back(static_cast<char>((bits >> (8 * i)) & 0xFFu));
}

std::string LowerExtension(const std::string& path) {
  const size_t slash = path.find_last_of("/\\");
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string extension = path.substr(dot);
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

void WriteFile(const std::string& path, const std::string& header,
               const std::vector<char>& payload) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) throw InputError(path + ": cannot be written (no such folder, or no permission)");
  file.write(header.data(), static_cast<std::streamsize>(header.size()));
  file.write(payload.data(), static_cast<std::streamsize>(payload.size()));
  file.close();
  if (!file) throw InputError(path + ": cannot be written (disk full?)");
}

// Binary little-endian PLY of the valid points only, each with its disparity.
void WritePly(const std::string& path, const OrganizedCloud& cloud) {
  std::vector<char> payload;
  payload.reserve(static_cast<size_t>(cloud.ValidCount()) * 16);
  int count = 0;
  for (int r = 0; r < cloud.points_m.rows; ++r) {
    const cv::Vec3f* points = cloud.points_m.ptr<cv::Vec3f>(r);
    const float* disparity = cloud.disparity_px.ptr<float>(r);
    const uint8_t* valid = cloud.valid.ptr<uint8_t>(r);
    for (int c = 0; c < cloud.points_m.cols; ++c) {
      if (!valid[c]) continue;
      for (int k = 0; k < 3; ++k) AppendFloatLE(points[c][k], &payload);
      AppendFloatLE(disparity[c], &payload);
      ++count;
    }
  }
  const std::string header =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment pallet: camera frame (rectified left camera, x right, y down, z forward), "
      "metres\n"
      "comment pallet: search window " +
      std::to_string(cloud.roi_px.x) + " " + std::to_string(cloud.roi_px.y) + " " +
      std::to_string(cloud.roi_px.width) + " " + std::to_string(cloud.roi_px.height) +
      " px\n"
      "element vertex " +
      std::to_string(count) +
      "\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "property float disparity\n"
      "end_header\n";
  WriteFile(path, header, payload);
}

// PCD v0.7, binary: the whole organised grid, NaN for invalid points.
void WritePcd(const std::string& path, const OrganizedCloud& cloud) {
  const int width = cloud.points_m.cols;
  const int height = cloud.points_m.rows;
  std::vector<char> payload;
  payload.reserve(static_cast<size_t>(width) * height * 12);
  for (int r = 0; r < height; ++r) {
    const cv::Vec3f* points = cloud.points_m.ptr<cv::Vec3f>(r);
    const uint8_t* valid = cloud.valid.ptr<uint8_t>(r);
    for (int c = 0; c < width; ++c) {
      for (int k = 0; k < 3; ++k) AppendFloatLE(valid[c] ? points[c][k] : kNaN, &payload);
    }
  }
  const std::string header =
      "# .PCD v0.7 - Point Cloud Data file format\n"
      "VERSION 0.7\n"
      "FIELDS x y z\n"
      "SIZE 4 4 4\n"
      "TYPE F F F\n"
      "COUNT 1 1 1\n"
      "WIDTH " +
      std::to_string(width) +
      "\n"
      "HEIGHT " +
      std::to_string(height) +
      "\n"
      "VIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS " +
      std::to_string(static_cast<long long>(width) * height) +
      "\n"
      "DATA binary\n";
  WriteFile(path, header, payload);
}

// One row of MakeOrganizedCloud: each pixel without branches (validity is unpredictable at
// edges), so the loop vectorises. x / z = x0_over_z + c x_step, z = fb / d.
PALLET_VECTOR_CLONES
void CloudRow(const float* __restrict__ d_in, const uint8_t* __restrict__ valid_in, int width,
              float x0_over_z, float x_step, float y_over_z, float fb, float* __restrict__ points,
              float* __restrict__ d_out, uint8_t* __restrict__ valid_out) {
  constexpr float kInfinity = std::numeric_limits<float>::infinity();
  for (int c = 0; c < width; ++c) {
    const float d = d_in[c];
    // NaN fails the first comparison, infinity the second.
    const bool valid = (valid_in[c] != 0) & (d > 0.0f) & (d < kInfinity);
    const float z = fb / (valid ? d : kNaN);  // an unconditional division vectorises
    const float x_over_z = x0_over_z + static_cast<float>(c) * x_step;
    points[3 * c] = x_over_z * z;
    points[3 * c + 1] = y_over_z * z;
    points[3 * c + 2] = z;
    d_out[c] = valid ? d : kNaN;
    valid_out[c] = valid ? 255 : 0;
  }
}

}  // namespace

// A pixel is a point when the map marks it valid (or has no mask) and its disparity is finite
// and positive; every other pixel is NaN in both points_m and disparity_px.
OrganizedCloud MakeOrganizedCloud(const DisparityMap& disparity, const Rectification& rect) {
  const double f = rect.P1(0, 0);
  const double fy = rect.P1(1, 1);
  const double cx = rect.P1(0, 2);
  const double cy = rect.P1(1, 2);
  const double baseline_m = rect.BaselineM();
  if (!(std::isfinite(f) && std::isfinite(fy) && f > 0.0 && fy > 0.0 && std::isfinite(cx) &&
        std::isfinite(cy))) {
    throw std::invalid_argument("MakeOrganizedCloud: the rectified camera P1 is not usable");
  }
  if (!(std::isfinite(baseline_m) && baseline_m > 0.0)) {
    throw std::invalid_argument("MakeOrganizedCloud: the rectified baseline is not positive");
  }
  const cv::Size size = disparity.roi_px.size();
  if (size.width < 0 || size.height < 0) {
    throw std::invalid_argument("MakeOrganizedCloud: the disparity map's roi has a negative size");
  }
  if (!disparity.disparity_px.empty() || size.area() > 0) {
    if (disparity.disparity_px.type() != CV_32FC1 || disparity.disparity_px.size() != size) {
      throw std::invalid_argument(
          "MakeOrganizedCloud: disparity_px must be CV_32F of the roi's size");
    }
    if (!disparity.valid.empty() &&
        (disparity.valid.type() != CV_8UC1 || disparity.valid.size() != size)) {
      throw std::invalid_argument("MakeOrganizedCloud: valid must be CV_8U of the roi's size");
    }
  }

  OrganizedCloud cloud;
  cloud.roi_px = disparity.roi_px;
  cloud.points_m.create(size, CV_32FC3);
  cloud.disparity_px.create(size, CV_32FC1);
  cloud.valid.create(size, CV_8UC1);
  if (size.area() == 0) return cloud;
  const double f_times_b = f * baseline_m;
  // Rows side by side (CloudRow). No mask: every pixel may be valid.
  const cv::Mat mask =
      disparity.valid.empty() ? cv::Mat(size, CV_8U, cv::Scalar(255)) : disparity.valid;
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int r = rows.start; r < rows.end; ++r) {
      const float* d_in = disparity.disparity_px.ptr<float>(r);
      const uint8_t* valid_in = mask.ptr<uint8_t>(r);
      float* points = cloud.points_m.ptr<float>(r);  // x, y, z per pixel
      float* d_out = cloud.disparity_px.ptr<float>(r);
      uint8_t* valid_out = cloud.valid.ptr<uint8_t>(r);
      const float y_over_z = static_cast<float>((disparity.roi_px.y + r - cy) / fy);
      const float x0_over_z = static_cast<float>((disparity.roi_px.x - cx) / f);
      CloudRow(d_in, valid_in, size.width, x0_over_z, static_cast<float>(1.0 / f), y_over_z,
               static_cast<float>(f_times_b), points, d_out, valid_out);
    }
  });
  return cloud;
}

void WriteCloud(const std::string& path, const OrganizedCloud& cloud) {
  const std::string extension = LowerExtension(path);
  if (extension != ".ply" && extension != ".pcd") {
    throw InputError(path + ": unknown point cloud format '" + extension +
                     "' (the file name must end in .ply or .pcd)");
  }
  const cv::Size size = cloud.points_m.size();
  if ((!cloud.points_m.empty() && cloud.points_m.type() != CV_32FC3) ||
      cloud.valid.size() != size || (!cloud.valid.empty() && cloud.valid.type() != CV_8UC1) ||
      cloud.disparity_px.size() != size ||
      (!cloud.disparity_px.empty() && cloud.disparity_px.type() != CV_32FC1)) {
    throw std::invalid_argument(
        "WriteCloud: points_m (CV_32FC3), disparity_px (CV_32F) and valid (CV_8U) must have one "
        "size");
  }
  if (extension == ".ply") {
    WritePly(path, cloud);
  } else {
    WritePcd(path, cloud);
  }
}

}  // namespace pallet
