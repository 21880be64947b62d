#pragma once

// Internal: reading the small files that OpenCV's FileStorage writes (rigs, truck_from_camera)
// with yaml-cpp, the parser the scene files go through. OpenCV 4.6's own parser hangs on some
// malformed text of a few bytes ("%YAML:1.0\n c:3\nmag-\n.") and lets std::length_error out on
// others ("%YAML:1.0\n s:3\n :"); tests/core/stereo_rig_test.cc keeps them. YAML as FileStorage
// writes it (the "%YAML:1.0" line, !!opencv-matrix maps) and JSON are read; XML is not.
#include <string>

#include <yaml-cpp/yaml.h>
#include <opencv2/core.hpp>

namespace pallet::internal {

// The top-level map of a FileStorage text. Throws InputError naming `source` when the text is
// empty, XML, not YAML or JSON (with the line and column), or not a map of keys.
YAML::Node ParseStorageText(const std::string& text, const std::string& source);

// The text of a small file (at most `max_bytes`), checked to be a regular file that is not empty.
// Throws InputError naming the file.
std::string ReadSmallFile(const std::string& path, size_t max_bytes);

// An !!opencv-matrix: a map of rows, cols, dt (one channel: "d", "f", "i", ...) and data (a list
// of rows x cols numbers, or none for an empty matrix), as a CV_64F matrix. Each side is checked
// against `max_side` before anything is allocated. Returns false with what is wrong in `*why`, as
// the end of a sentence that starts "key 'M1'": ": expected ...", " holds a non-finite number".
bool ReadStorageMatrix(const YAML::Node& node, int max_side, cv::Mat* matrix, std::string* why);

// A number as OpenCV writes one, with its spellings of NaN and infinity (".Nan", ".Inf", "-.Inf").
// False when the scalar is not a number.
bool ReadStorageNumber(const YAML::Node& node, double* value);

}  // namespace pallet::internal
