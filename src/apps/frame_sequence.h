#pragma once

// A sequence of stereo frames for the frame commands (`locate`, `rack`, `check-volume`): a folder
// of pairs named *left*/*right* or of side-by-side images, or a side-by-side video file read as
// fast as it is processed; and the JSON lines they write.
#include <fstream>
#include <functional>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pallet/core/stereo_rig.h"

namespace pallet::apps {

struct SequenceFrame {
  std::string name;
  std::string left, right, sbs;  // files
  std::string orphan;            // why the frame cannot be read (an image without its partner)
};

// The frames of a folder: pairs named *left*/*right* (in any case), or side-by-side images. An
// image of a pair without its partner is a frame of its own, with the reason in `orphan`.
std::vector<SequenceFrame> ListFolder(const std::string& folder);

// Every frame of the folder or the video file at `path`, in order: `frame(left, right, source)`
// with the views checked against the rig, or `bad(why, source)` for a frame that cannot be read
// (the sequence goes on). Returns whether the input was read to its end (false: a video that
// ended before the frames its header announced). Throws InputError for a path that is neither a
// folder nor a video, or an empty folder.
bool ForEachFrame(
    const std::string& path, const StereoRig& rig, const std::string& rig_path,
    const std::function<void(const cv::Mat& left, const cv::Mat& right, const std::string& source)>&
        frame,
    const std::function<void(const std::string& why, const std::string& source)>& bad);

// The JSON lines of a sequence (to `json_path`, or stdout when it is empty), each frame's result
// with its index and source first; the statuses counted for the summary line on stderr.
class SequenceLines {
 public:
  explicit SequenceLines(const std::string& json_path);  // InputError when it cannot write
  void Emit(const std::string& result_json, const std::string& status, const std::string& source);
  // "pallet <command>: N frames: found 3 no_rack 1 ..."
  void PrintCounts(const std::string& command) const;

 private:
  std::ofstream file_;
  std::ostream* out_ = nullptr;
  std::map<std::string, int> counts_;
  int index_ = 0;
};

// `json` (an object, perhaps followed by white space, which is kept) with one more key at its
// end.
std::string WithKey(std::string json, const std::string& key, const std::string& value_json);
// {"frame": index, "source": "...", ...the keys of `json`}.
std::string WithSource(const std::string& json, int index, const std::string& source);

}  // namespace pallet::apps
