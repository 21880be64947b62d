#pragma once

// Live input for the truck: a camera (or a recorded video read at the camera's rate) on its own
// thread, feeding a bounded queue that the localizer takes frames from. The newest frame wins:
// when the localizer falls behind, the oldest waiting frame is dropped and counted, so the queue
// never grows and a result is never about a stale frame.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <opencv2/core.hpp>

#include "pallet/core/status.h"

namespace pallet {

// A frame as it reached the program (decoded, before any processing).
struct CapturedFrame {
  cv::Mat image;  // as the source gives it: side by side, colour or grey
  int index = 0;  // the source's frame number from 0, dropped frames included
  std::chrono::steady_clock::time_point arrival;      // for latency
  std::chrono::system_clock::time_point arrival_utc;  // for the record
};

// A bounded first-in first-out queue between one producer and one consumer.
class FrameQueue {
 public:
  enum class Policy {
    kDropOldest,  // a live camera: a full queue drops its oldest frame (counted)
    kBlock,       // a recording read as fast as it is processed: the producer waits
  };
  enum class PopStatus { kFrame, kTimeout, kClosed };

  FrameQueue(size_t capacity, Policy policy);  // capacity >= 1

  // Adds a frame; false (and the frame is not queued) once the queue is closed.
  bool Push(CapturedFrame frame);
  // The oldest waiting frame, waiting up to `timeout` for one; kClosed once the queue is closed
  // and empty.
  PopStatus Pop(CapturedFrame* frame, std::chrono::milliseconds timeout);
  // No more frames: a waiting producer returns, Pop gives what is left, then kClosed.
  void Close();

  int dropped() const;       // frames dropped because the queue was full
  size_t max_depth() const;  // the most frames that waited at once
  size_t depth() const;

 private:
  const size_t capacity_;
  const Policy policy_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<CapturedFrame> frames_;
  bool closed_ = false;
  int dropped_ = 0;
  size_t max_depth_ = 0;
};

// Where frames come from. Read is called from the capture thread only.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame; false at the end of the input, with why in `end_reason` (empty for the
  // normal end of a recording). May block while the device waits for its next frame.
  virtual bool Read(cv::Mat* frame, std::string* end_reason) = 0;
  // What the source is, for messages ("/dev/video0", "run.mkv").
  virtual std::string name() const = 0;
};

// A side-by-side stereo camera through V4L2 (a ZED: 2560x720 for HD720, 3840x1080 for HD1080).
// `device` is an index ("0") or a path ("/dev/video0"). Throws InputError when there is no
// such device, it cannot be opened, or it does not give frames of `frame_size_px`.
struct CameraOptions {
  cv::Size frame_size_px{2560, 720};  // both views side by side
  double rate_hz = 60.0;
  // A frame is taken as lost when none comes for this long (an unplugged camera).
  double stall_timeout_ms = 2000.0;
};
std::unique_ptr<FrameSource> OpenCamera(const std::string& device, const CameraOptions& options);

// A recorded side-by-side video. With `paced`, frame i is released at i / (its frame rate)
// after the first, as a camera would deliver it (frames the consumer has not taken are then
// dropped by a kDropOldest queue); otherwise as fast as it is read. The end of a file that
// holds fewer frames than its header announced is reported in the end reason. Throws
// InputError when the file cannot be opened as a video.
std::unique_ptr<FrameSource> OpenVideoFile(const std::string& path, bool paced);

// Runs a source on its own thread, stamping each frame's arrival and pushing it into `queue`;
// at the end of the input it closes the queue. (The thread shares the queue, so a thread left
// blocked in a dead device never pushes into a queue that is gone.)
class CaptureThread {
 public:
  CaptureThread(std::unique_ptr<FrameSource> source, std::shared_ptr<FrameQueue> queue);
  // Stops reading and joins the thread; a thread blocked inside a device that no longer answers
  // is left to the process's end rather than waited for.
  ~CaptureThread();
  CaptureThread(const CaptureThread&) = delete;
  CaptureThread& operator=(const CaptureThread&) = delete;

  void Stop();
  bool finished() const;
  std::string end_reason() const;  // valid once finished
  int frames_read() const;

 private:
  struct State;
  std::shared_ptr<State> state_;
  std::thread thread_;
};

}  // namespace pallet
