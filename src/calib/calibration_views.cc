// The chessboard's corners in every view of a stereo calibration, each image's search within a
// time limit, and the hints for a board that was not found.
#include "calibration_views.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "pallet/core/error.h"

namespace pallet::calibration_internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// FindBoardCorners within options.max_seconds_per_image: the search runs on a thread of its
// own; when it takes longer, *timed_out is set, false returned, and the thread is added to
// `stragglers`, which the caller joins before it returns (a thread inside OpenCV must not
// outlive the program's static objects).
bool FindBoardCornersWithin(const CornerDetectionOptions& options, const CalibrationBoard& board,
                            const cv::Mat& image, std::vector<cv::Point2f>* corners,
                            bool* timed_out, std::vector<std::thread>* stragglers) {
  *timed_out = false;
  if (!(options.max_seconds_per_image > 0)) {
    return FindBoardCorners(options, board, image, corners);
  }
  struct Shared {
    std::mutex mutex;
    std::condition_variable done_cv;
    bool done = false;
    bool found = false;
    std::vector<cv::Point2f> corners;
    std::exception_ptr error;
  };
  auto shared = std::make_shared<Shared>();
  const auto start = std::chrono::steady_clock::now();
  std::thread search([shared, options, board, image]() {
    std::vector<cv::Point2f> found_corners;
    bool found = false;
    std::exception_ptr error;
    try {
      found = FindBoardCorners(options, board, image, &found_corners);
    } catch (...) {
      error = std::current_exception();
    }
    const std::lock_guard<std::mutex> lock(shared->mutex);
    shared->found = found;
    shared->corners = std::move(found_corners);
    shared->error = error;
    shared->done = true;
    shared->done_cv.notify_all();
  });
  std::unique_lock<std::mutex> lock(shared->mutex);
  const auto limit = std::chrono::duration<double>(options.max_seconds_per_image);
  if (!shared->done_cv.wait_for(lock, limit, [&] { return shared->done; })) {
    *timed_out = true;
    lock.unlock();
    stragglers->push_back(std::move(search));
    return false;
  }
  lock.unlock();
  search.join();
  // A search that finished before the wait began (this thread was not scheduled meanwhile) but
  // took longer than the bound ran out of its time as well: the bound is on the search's time,
  // not on this thread's luck.
  if (std::chrono::steady_clock::now() - start > limit) {
    *timed_out = true;
    return false;
  }
  if (shared->error) std::rethrow_exception(shared->error);
  *corners = std::move(shared->corners);
  return shared->found;
}

}  // namespace

// Finds the corners of every view in both images. The two lists of a view are put in the same
// order (OpenCV may start either image's list at either end of the board): the cameras look
// nearly the same way, so the first-to-last corner vectors must point the same way.
std::vector<CalibrationViewResult> DetectViews(const CornerDetectionOptions& detection,
                                               const CalibrationBoard& board,
                                               const std::vector<CalibrationView>& views,
                                               cv::Size* image_size) {
  std::vector<CalibrationViewResult> results;
  int timeouts = 0;
  bool any_found = false;
  // The searches that ran out of time finish on their own threads while the next views are
  // searched; they are joined before this returns (or throws).
  std::vector<std::thread> stragglers;
  struct Joiner {
    std::vector<std::thread>* threads;
    ~Joiner() {
      for (std::thread& t : *threads) t.join();
    }
  } joiner{&stragglers};
  for (size_t i = 0; i < views.size(); ++i) {
    const CalibrationView& view = views[i];
    if (view.left.empty() || view.right.empty()) {
      throw InputError("view " + std::to_string(i + 1) + " (" +
                       (view.left.empty() ? view.left_name : view.right_name) +
                       "): the image is empty");
    }
    if (view.left.size() != view.right.size()) {
      throw InputError("view " + std::to_string(i + 1) + ": the left image " + view.left_name +
                       " is " + std::to_string(view.left.cols) + "x" +
                       std::to_string(view.left.rows) + " but the right image " + view.right_name +
                       " is " + std::to_string(view.right.cols) + "x" +
                       std::to_string(view.right.rows));
    }
    if (i == 0) {
      *image_size = view.left.size();
    } else if (view.left.size() != *image_size) {
      throw InputError("view " + std::to_string(i + 1) + " (" + view.left_name + ") is " +
                       std::to_string(view.left.cols) + "x" + std::to_string(view.left.rows) +
                       " but the first view is " + std::to_string(image_size->width) + "x" +
                       std::to_string(image_size->height) + "; all views need one image size");
    }
    CalibrationViewResult result;
    result.left_name = view.left_name;
    result.right_name = view.right_name;
    // After max_timeouts images ran out of time with no board found anywhere, the rest are not
    // searched: a wrong --board would take minutes per view.
    if (timeouts >= detection.max_timeouts && !any_found) {
      result.timed_out = true;
      results.push_back(std::move(result));
      continue;
    }
    bool left_late = false, right_late = false;
    result.found_left = FindBoardCornersWithin(detection, board, view.left, &result.left_corners,
                                               &left_late, &stragglers);
    result.found_right = FindBoardCornersWithin(detection, board, view.right, &result.right_corners,
                                                &right_late, &stragglers);
    result.timed_out = left_late || right_late;
    timeouts += (left_late ? 1 : 0) + (right_late ? 1 : 0);
    any_found |= result.found_left || result.found_right;
    if (result.found_left && result.found_right) {
      const cv::Point2f left_axis = result.left_corners.back() - result.left_corners.front();
      const cv::Point2f right_axis = result.right_corners.back() - result.right_corners.front();
      if (left_axis.dot(right_axis) < 0.0f) {
        std::reverse(result.right_corners.begin(), result.right_corners.end());
      }
    }
    result.rms_px = kNaN;
    result.epipolar_rms_px = kNaN;
    result.board_area_fraction = kNaN;
    result.board_tilt_deg = kNaN;
    result.board_distance_m = kNaN;
    results.push_back(std::move(result));
  }
  return results;
}

// When the board was found in no image at all: the sizes a user most often gives instead of
// the board's inner corners (its squares counted, one count off), tried on the left images of
// the first few views. "" when none is found either (or the board was found somewhere).
std::string BoardSizeHint(const CornerDetectionOptions& detection, const CalibrationBoard& board,
                          const std::vector<CalibrationView>& views,
                          const std::vector<CalibrationViewResult>& results) {
  for (const CalibrationViewResult& r : results) {
    if (r.found_left || r.found_right) return "";
  }
  constexpr size_t kViewsTried = 3;
  const int w = board.inner_corners.width, h = board.inner_corners.height;
  const cv::Size candidates[] = {{w - 1, h - 1}, {w + 1, h + 1}, {w - 1, h},
                                 {w, h - 1},     {w + 1, h},     {w, h + 1}};
  const size_t tried = std::min(kViewsTried, views.size());
  for (const cv::Size& size : candidates) {
    if (size.width < 2 || size.height < 2) continue;
    CalibrationBoard other = board;
    other.inner_corners = size;
    size_t found = 0;
    for (size_t i = 0; i < tried; ++i) {
      std::vector<cv::Point2f> corners;
      found += FindBoardCorners(detection, other, views[i].left, &corners) ? 1 : 0;
    }
    if (found > 0) {
      return "; no " + std::to_string(w) + "x" + std::to_string(h) + " board in any view, but a " +
             std::to_string(size.width) + "x" + std::to_string(size.height) +
             " board was found in " + std::to_string(found) + " of the " + std::to_string(tried) +
             " views tried: --board counts the inner corners (where four squares meet), not "
             "the squares";
    }
  }
  return "";
}

// "; N views were skipped ..." when the detector ran out of time on some images.
std::string TimeoutNote(const CornerDetectionOptions& detection,
                        const std::vector<CalibrationViewResult>& results) {
  int late = 0;
  for (const CalibrationViewResult& r : results) late += r.timed_out ? 1 : 0;
  if (late == 0) return "";
  std::ostringstream note;
  note << "; " << late << " views were skipped: the board's search took longer than "
       << detection.max_seconds_per_image << " s per image (OpenCV's detector is slow when the "
       << "board is not the size --board gives)";
  return note.str();
}

std::vector<std::string> NotFoundNames(const std::vector<CalibrationViewResult>& views) {
  std::vector<std::string> names;
  for (const CalibrationViewResult& view : views) {
    if (!view.found_left) names.push_back(view.left_name + " (left)");
    if (!view.found_right) names.push_back(view.right_name + " (right)");
  }
  return names;
}

}  // namespace pallet::calibration_internal
