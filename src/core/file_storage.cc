#include "file_storage.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "pallet/core/error.h"

namespace pallet::internal {
namespace {

// The element types of OpenCV's dt, one channel each.
constexpr const char* kElementTypes = "ucwsifd";

bool ReadSide(const YAML::Node& node, int max_side, int* side) {
  return node && node.IsScalar() && YAML::convert<int>::decode(node, *side) && *side >= 0 &&
         *side <= max_side;
}

}  // namespace

YAML::Node ParseStorageText(const std::string& text, const std::string& source) {
  const size_t start = text.find_first_not_of(" \t\r\n");
  if (start == std::string::npos) throw InputError(source + ": the file is empty");
  if (text.compare(start, 5, "<?xml") == 0) {
    throw InputError(source + ": an XML file; only YAML and JSON files are read");
  }
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::ostringstream message;
    message << source << ": not a valid OpenCV FileStorage file (YAML with a first line "
            << "%YAML:1.0, or JSON): ";
    if (!e.mark.is_null())
      message << "line " << e.mark.line + 1 << ", column " << e.mark.column + 1 << ": ";
    message << e.msg;
    throw InputError(message.str());
  }
}

std::string ReadSmallFile(const std::string& path, size_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code error;
  if (!fs::is_regular_file(path, error)) {
    throw InputError(path + ": " +
                     (fs::exists(path, error) ? "is not a regular file" : "no such file"));
  }
  const std::uintmax_t size = fs::file_size(path, error);
  if (!error && size == 0) throw InputError(path + ": the file is empty");
  if (!error && size > max_bytes) {
    throw InputError(path + ": the file has " + std::to_string(size) + " bytes, more than the " +
                     std::to_string(max_bytes) + " such a file can have");
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path + ": cannot be opened for reading");
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

bool ReadStorageNumber(const YAML::Node& node, double* value) {
  if (!node.IsScalar()) return false;
  if (YAML::convert<double>::decode(node, *value)) return true;
  std::string text = node.Scalar();
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (text == ".nan") {
    *value = std::numeric_limits<double>::quiet_NaN();
  } else if (text == ".inf" || text == "+.inf") {
    *value = std::numeric_limits<double>::infinity();
  } else if (text == "-.inf") {
    *value = -std::numeric_limits<double>::infinity();
  } else {
    return false;
  }
  return true;
}

bool ReadStorageMatrix(const YAML::Node& node, int max_side, cv::Mat* matrix, std::string* why) {
  if (!node.IsMap()) {
    *why = ": expected an !!opencv-matrix with rows, cols, dt and data";
    return false;
  }
  int rows = 0, cols = 0;
  if (!ReadSide(node["rows"], max_side, &rows) || !ReadSide(node["cols"], max_side, &cols)) {
    *why = ": expected an !!opencv-matrix with integer rows and cols of at most " +
           std::to_string(max_side);
    return false;
  }
  const YAML::Node dt = node["dt"];
  const std::string type = dt && dt.IsScalar() ? dt.Scalar() : "";
  const bool one_channel = type.size() == 1 || (type.size() == 2 && type[0] == '1');
  if (type.empty() || std::string(kElementTypes).find(type.back()) == std::string::npos) {
    *why = ": expected an !!opencv-matrix with a dt of u, c, w, s, i, f or d";
    return false;
  }
  if (!one_channel) {
    *why = ": expected a single-channel matrix";
    return false;
  }
  const YAML::Node data = node["data"];
  if (!data || !data.IsSequence()) {
    *why = ": expected an !!opencv-matrix with its data as a list of numbers";
    return false;
  }
  if (data.size() == 0) {  // as OpenCV reads it: an empty matrix
    *matrix = cv::Mat();
    return true;
  }
  if (data.size() != static_cast<size_t>(rows) * cols) {
    *why = ": expected an !!opencv-matrix, got a malformed one (" + std::to_string(data.size()) +
           " numbers for " + std::to_string(rows) + "x" + std::to_string(cols) + ")";
    return false;
  }
  cv::Mat values(rows, cols, CV_64F);
  int i = 0;
  for (const YAML::Node& element : data) {
    double value = 0.0;
    if (!ReadStorageNumber(element, &value)) {
      *why = ": expected an !!opencv-matrix, got a malformed one (data[" + std::to_string(i) +
             "] is not a number)";
      return false;
    }
    if (!std::isfinite(value)) {
      *why = " holds a non-finite number";
      return false;
    }
    values.at<double>(i++) = value;
  }
  *matrix = values;
  return true;
}

}  // namespace pallet::internal
