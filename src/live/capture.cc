// The capture thread, its queue, and the V4L2 camera and video file sources.
#include "pallet/live/capture.h"

#include <cctype>
#include <stdexcept>

#include <opencv2/videoio.hpp>

#include "../core/steady_clock.h"
#include "pallet/core/error.h"

namespace pallet {

FrameQueue::FrameQueue(size_t capacity, Policy policy) : capacity_(capacity), policy_(policy) {
  if (capacity < 1) throw std::invalid_argument("FrameQueue: capacity must be at least 1");
}

bool FrameQueue::Push(CapturedFrame frame) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (policy_ == Policy::kBlock) {
    changed_.wait(lock, [&] { return closed_ || frames_.size() < capacity_; });
  }
  if (closed_) return false;
  if (frames_.size() >= capacity_) {
    frames_.pop_front();  // the newest frame wins
    ++dropped_;
  }
  frames_.push_back(std::move(frame));
  max_depth_ = std::max(max_depth_, frames_.size());
  lock.unlock();
  changed_.notify_all();
  return true;
}

FrameQueue::PopStatus FrameQueue::Pop(CapturedFrame* frame, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!changed_.wait_for(lock, timeout, [&] { return closed_ || !frames_.empty(); })) {
    return PopStatus::kTimeout;
  }
  if (frames_.empty()) return PopStatus::kClosed;
  *frame = std::move(frames_.front());
  frames_.pop_front();
  lock.unlock();
  changed_.notify_all();
  return PopStatus::kFrame;
}

void FrameQueue::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  changed_.notify_all();
}

int FrameQueue::dropped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

size_t FrameQueue::max_depth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return max_depth_;
}

size_t FrameQueue::depth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return frames_.size();
}

namespace {

std::string SizeText(cv::Size size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

// Reads a cv::VideoCapture, turning OpenCV's exceptions into the end of the input.
bool ReadCapture(cv::VideoCapture* capture, cv::Mat* frame) {
  try {
    return capture->read(*frame) && !frame->empty();
  } catch (const cv::Exception&) {
    return false;
  }
}

class CameraSource : public FrameSource {
 public:
  CameraSource(std::string device, cv::VideoCapture capture)
      : device_(std::move(device)), capture_(std::move(capture)) {}

  bool Read(cv::Mat* frame, std::string* end_reason) override {
    if (!ReadCapture(&capture_, frame)) {
      *end_reason = device_ + ": the camera stopped giving frames (unplugged?) after " +
                    std::to_string(frames_) + " frames";
      return false;
    }
    ++frames_;
    return true;
  }
  std::string name() const override { return device_; }

 private:
  std::string device_;
  cv::VideoCapture capture_;
  int frames_ = 0;
};

class VideoFileSource : public FrameSource {
 public:
  VideoFileSource(std::string path, cv::VideoCapture capture, bool paced)
      : path_(std::move(path)), capture_(std::move(capture)), paced_(paced) {
    announced_ = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_COUNT));
    const double fps = capture_.get(cv::CAP_PROP_FPS);
    period_ = fps > 0 && fps < 1000 ? std::chrono::duration<double>(1.0 / fps)
                                    : std::chrono::duration<double>(1.0 / 30.0);
  }

  bool Read(cv::Mat* frame, std::string* end_reason) override {
    if (!ReadCapture(&capture_, frame)) {
      if (read_ == 0) {
        *end_reason = path_ + ": the video has no frame that can be read";
      } else if (announced_ > 0 && read_ < announced_) {
        *end_reason = "the video ended early: " + std::to_string(read_) + " of " +
                      std::to_string(announced_) + " frames announced by its header could be read";
      }
      return false;
    }
    if (paced_) {
      // Released at the camera's time for this frame, not before.
      if (read_ == 0) start_ = SteadyClock::now();
      const auto due = start_ + std::chrono::duration_cast<SteadyClock::duration>(period_ * read_);
      std::this_thread::sleep_until(due);
    }
    ++read_;
    return true;
  }
  std::string name() const override { return path_; }

 private:
  std::string path_;
  cv::VideoCapture capture_;
  bool paced_;
  int announced_ = 0;
  int read_ = 0;
  std::chrono::duration<double> period_;
  SteadyClock::time_point start_;
};

}  // namespace

std::unique_ptr<FrameSource> OpenCamera(const std::string& device, const CameraOptions& options) {
  if (options.frame_size_px.width <= 0 || options.frame_size_px.height <= 0 ||
      options.rate_hz <= 0) {
    throw InputError("camera " + device + ": the mode needs a frame size and a rate");
  }
  bool is_index = !device.empty();
  for (const char c : device) is_index &= std::isdigit(static_cast<unsigned char>(c)) != 0;
  const std::string path = is_index ? "/dev/video" + device : device;
  cv::VideoCapture capture;
  try {
    if (is_index) {
      capture.open(std::stoi(device), cv::CAP_V4L2);
    } else {
      capture.open(path, cv::CAP_V4L2);
    }
  } catch (const cv::Exception&) {
  }
  if (!capture.isOpened()) {
    throw InputError(path + ": no camera there, or it cannot be opened (V4L2)");
  }
  capture.set(cv::CAP_PROP_FRAME_WIDTH, options.frame_size_px.width);
  capture.set(cv::CAP_PROP_FRAME_HEIGHT, options.frame_size_px.height);
  capture.set(cv::CAP_PROP_FPS, options.rate_hz);
  // The mode the camera settled on is what its first frame shows.
  cv::Mat first;
  if (!ReadCapture(&capture, &first)) throw InputError(path + ": the camera gives no frame");
  if (first.size() != options.frame_size_px) {
    throw InputError(path + ": the camera gives " + SizeText(first.size()) +
                     " frames, the mode needs " + SizeText(options.frame_size_px) +
                     " (two views side by side)");
  }
  return std::make_unique<CameraSource>(path, std::move(capture));
}

std::unique_ptr<FrameSource> OpenVideoFile(const std::string& path, bool paced) {
  cv::VideoCapture capture;
  try {
    // FFmpeg only: trying every backend would probe cameras (and USB buses) for a file name.
    capture.open(path, cv::CAP_FFMPEG);
  } catch (const cv::Exception&) {
  }
  if (!capture.isOpened()) throw InputError(path + ": cannot be opened as a video");
  return std::make_unique<VideoFileSource>(path, std::move(capture), paced);
}

struct CaptureThread::State {
  std::unique_ptr<FrameSource> source;
  std::shared_ptr<FrameQueue> queue;
  std::atomic<bool> stop{false};
  std::atomic<bool> finished{false};
  std::atomic<int> frames_read{0};
  std::mutex mutex;
  std::string end_reason;
};

CaptureThread::CaptureThread(std::unique_ptr<FrameSource> source, std::shared_ptr<FrameQueue> queue)
    : state_(std::make_shared<State>()) {
  state_->source = std::move(source);
  state_->queue = std::move(queue);
  // The thread holds the state: it outlives this object if the device never answers.
  thread_ = std::thread([state = state_] {
    std::string reason;
    int index = 0;
    while (!state->stop) {
      CapturedFrame frame;
      std::string why;
      bool ok = false;
      try {
        ok = state->source->Read(&frame.image, &why);
      } catch (const std::exception& e) {
        why = state->source->name() + ": " + e.what();
      }
      if (!ok) {
        reason = why;
        break;
      }
      frame.arrival = SteadyClock::now();
      frame.arrival_utc = std::chrono::system_clock::now();
      frame.index = index++;
      state->frames_read = index;
      if (state->stop || !state->queue->Push(std::move(frame))) break;
    }
    {
      std::lock_guard<std::mutex> lock(state->mutex);
      state->end_reason = reason;
    }
    state->finished = true;
    state->queue->Close();
  });
}

CaptureThread::~CaptureThread() {
  Stop();
  // A source that returns joins at once; one blocked in a dead device is left behind.
  const auto deadline = SteadyClock::now() + std::chrono::milliseconds(500);
  while (!state_->finished && SteadyClock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (state_->finished) {
    thread_.join();
  } else {
    thread_.detach();
  }
}

void CaptureThread::Stop() {
  state_->stop = true;
  state_->queue->Close();  // a producer waiting in a full kBlock queue returns
}

bool CaptureThread::finished() const { return state_->finished; }

std::string CaptureThread::end_reason() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->end_reason;
}

int CaptureThread::frames_read() const { return state_->frames_read; }

}  // namespace pallet
