// Sequences of stereo frames for the frame commands (frame_sequence.h).
#include "frame_sequence.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <stdexcept>

#include "../core/json_writer.h"
#include "frame_input.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"
#include "pallet/live/capture.h"

namespace pallet::apps {
namespace {

namespace fs = std::filesystem;

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

bool IsImageFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
         ext == ".pgm" || ext == ".ppm" || ext == ".bmp";
}

}  // namespace

// The frames of a folder: pairs named *left*/*right* (in any case), or side-by-side images. An
// image of a pair without its partner is a frame of its own, reported as bad_input by name.
std::vector<SequenceFrame> ListFolder(const std::string& folder) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (IsImageFile(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<SequenceFrame> frames;
  bool pairs = false;
  for (const fs::path& f : files) {
    const std::string lower = Lower(f.filename().string());
    pairs |= lower.find("left") != std::string::npos || lower.find("right") != std::string::npos;
  }
  // The files by their lower-case name, to find a partner whatever its case.
  std::map<std::string, fs::path> by_lower;
  for (const fs::path& f : files) by_lower[Lower(f.filename().string())] = f;
  for (const fs::path& f : files) {
    const std::string name = f.filename().string();
    const std::string lower = Lower(name);
    SequenceFrame frame;
    frame.name = name;
    if (!pairs) {
      frame.sbs = f.string();
      frames.push_back(frame);
      continue;
    }
    const size_t at_left = lower.find("left");
    const size_t at_right = lower.find("right");
    if (at_left != std::string::npos) {
      std::string partner = lower;
      partner.replace(at_left, 4, "right");
      const auto found = by_lower.find(partner);
      frame.left = f.string();
      if (found == by_lower.end()) {
        frame.orphan = "no right image for " + name;
      } else {
        frame.right = found->second.string();
      }
    } else if (at_right != std::string::npos) {
      std::string partner = lower;
      partner.replace(at_right, 5, "left");
      if (by_lower.count(partner)) continue;  // taken with its left image
      frame.orphan = "no left image for " + name;
    } else {
      frame.orphan = name + " is neither a left nor a right image (the folder holds pairs)";
    }
    frames.push_back(frame);
  }
  return frames;
}

bool ForEachFrame(
    const std::string& path, const StereoRig& rig, const std::string& rig_path,
    const std::function<void(const cv::Mat& left, const cv::Mat& right, const std::string& source)>&
        frame,
    const std::function<void(const std::string& why, const std::string& source)>& bad) {
  std::error_code error;
  if (fs::is_directory(path, error)) {
    const std::vector<SequenceFrame> frames = ListFolder(path);
    if (frames.empty()) throw InputError(path + ": no image files in the folder");
    for (const SequenceFrame& f : frames) {
      if (!f.orphan.empty()) {
        bad(f.orphan, f.name);
        continue;
      }
      cv::Mat left, right;
      try {
        ReadStereoInput({f.left, f.right, f.sbs, rig_path}, rig, &left, &right);
      } catch (const InputError& e) {
        bad(e.what(), f.name);
        continue;
      }
      frame(left, right, f.name);
    }
    return true;
  }
  if (!fs::is_regular_file(path, error)) throw InputError(path + ": no such folder or video file");
  const std::unique_ptr<FrameSource> video = OpenVideoFile(path, false);
  const std::string name = fs::path(path).filename().string();
  cv::Mat image;
  std::string end;
  for (int index = 0; video->Read(&image, &end); ++index) {
    const std::string source = name + "#" + std::to_string(index);
    cv::Mat left, right;
    try {
      SplitSideBySide(image, &left, &right);
      if (left.size() != rig.image_size) {
        throw InputError("the frame is " + SizeText(image.size()) + ", two views of " +
                         SizeText(left.size()) + ", but " + rig_path + " is calibrated for " +
                         SizeText(rig.image_size) + " images");
      }
    } catch (const InputError& e) {
      bad(e.what(), source);
      continue;
    }
    frame(left, right, source);
  }
  if (!end.empty()) {
    bad(end, name + "#end");
    return false;
  }
  return true;
}

std::string WithKey(std::string json, const std::string& key, const std::string& value_json) {
  // The closing brace is the last character but for a line's end after it (BeamJson and
  // VolumeJson end with one: taking it for the brace wrote the key after the object's end).
  std::string tail;
  while (!json.empty() && std::isspace(static_cast<unsigned char>(json.back()))) {
    tail.insert(tail.begin(), json.back());
    json.pop_back();
  }
  if (json.empty() || json.back() != '}') {
    throw std::logic_error("WithKey: not a JSON object");
  }
  json.pop_back();
  return json + ", \"" + key + "\": " + value_json + "}" + tail;
}

std::string WithSource(const std::string& json, int index, const std::string& source) {
  JsonWriter head;
  head.BeginObject().Key("frame").Value(index).Key("source").Value(source).EndObject();
  std::string h = head.str();
  h.pop_back();  // the closing brace
  return h + ", " + json.substr(1);
}

SequenceLines::SequenceLines(const std::string& json_path) {
  if (!json_path.empty()) {
    file_.open(json_path);
    if (!file_) throw InputError(json_path + ": cannot write");
  }
  out_ = json_path.empty() ? &std::cout : &file_;
}

void SequenceLines::Emit(const std::string& result_json, const std::string& status,
                         const std::string& source) {
  std::string json = result_json;
  while (!json.empty() && std::isspace(static_cast<unsigned char>(json.back()))) json.pop_back();
  *out_ << WithSource(json, index_++, source) << "\n";
  out_->flush();
  ++counts_[status];
}

void SequenceLines::PrintCounts(const std::string& command) const {
  std::cerr << "pallet " << command << ": " << index_ << " frames:";
  for (const auto& [status, n] : counts_) std::cerr << " " << status << " " << n;
  std::cerr << "\n";
}

}  // namespace pallet::apps
