// The live input: the queue's drop policy with a slow consumer, a recording read without loss,
// a source that stops answering (an unplugged camera), the end of input with its reason, pacing
// at a video's frame rate, and the errors for devices and files that are not there.
#include "pallet/live/capture.h"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "pallet/core/error.h"

namespace {

using namespace pallet;
using namespace std::chrono_literals;
using SteadyClock = std::chrono::steady_clock;

double MsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

CapturedFrame Numbered(int index) {
  CapturedFrame f;
  f.index = index;
  f.image = cv::Mat(2, 4, CV_8U, cv::Scalar(index));
  return f;
}

TEST(FrameQueue, FullQueueDropsItsOldestFrame) {
  FrameQueue queue(2, FrameQueue::Policy::kDropOldest);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(queue.Push(Numbered(i)));
  EXPECT_EQ(queue.dropped(), 3);
  EXPECT_EQ(queue.depth(), 2u);
  EXPECT_EQ(queue.max_depth(), 2u);
  CapturedFrame f;
  ASSERT_EQ(queue.Pop(&f, 10ms), FrameQueue::PopStatus::kFrame);
  EXPECT_EQ(f.index, 3);
  ASSERT_EQ(queue.Pop(&f, 10ms), FrameQueue::PopStatus::kFrame);
  EXPECT_EQ(f.index, 4);
  EXPECT_EQ(queue.Pop(&f, 10ms), FrameQueue::PopStatus::kTimeout);
  queue.Push(Numbered(5));
  queue.Close();
  EXPECT_FALSE(queue.Push(Numbered(6)));
  ASSERT_EQ(queue.Pop(&f, 10ms), FrameQueue::PopStatus::kFrame);  // what was left
  EXPECT_EQ(f.index, 5);
  EXPECT_EQ(queue.Pop(&f, 10ms), FrameQueue::PopStatus::kClosed);
  EXPECT_THROW(FrameQueue(0, FrameQueue::Policy::kBlock), std::invalid_argument);
}

// Gives `count` frames, `period` apart, then ends (with `end_reason`), or blocks until
// `release` when `block_at_end` (a camera that stops answering).
class FakeSource : public FrameSource {
 public:
  FakeSource(int count, std::chrono::milliseconds period, std::string end_reason = "",
             std::shared_ptr<std::atomic<bool>> release = nullptr)
      : count_(count), period_(period), end_reason_(end_reason), release_(release) {}
  bool Read(cv::Mat* frame, std::string* end_reason) override {
    if (read_ == count_) {
      while (release_ && !*release_) std::this_thread::sleep_for(1ms);
      *end_reason = end_reason_;
      return false;
    }
    std::this_thread::sleep_for(period_);
    *frame = cv::Mat(2, 4, CV_8U, cv::Scalar(read_++));
    return true;
  }
  std::string name() const override { return "fake"; }

 private:
  int count_;
  std::chrono::milliseconds period_;
  std::string end_reason_;
  std::shared_ptr<std::atomic<bool>> release_;
  int read_ = 0;
};

struct Consumed {
  std::vector<int> indices;
  FrameQueue::PopStatus last;
};

Consumed Consume(FrameQueue* queue, std::chrono::milliseconds work, size_t max_frames = 1000) {
  Consumed c;
  for (;;) {
    CapturedFrame f;
    c.last = queue->Pop(&f, 2000ms);
    if (c.last != FrameQueue::PopStatus::kFrame) break;
    EXPECT_EQ(f.image.at<uint8_t>(0, 0), f.index % 256);  // the frame is the one numbered
    EXPECT_LE(f.arrival, SteadyClock::now());
    c.indices.push_back(f.index);
    if (c.indices.size() == max_frames) break;
    std::this_thread::sleep_for(work);
  }
  return c;
}

// A camera faster than the localizer: frames are dropped, counted, and what is taken is in
// order and recent; the queue never holds more than its capacity.
TEST(CaptureThread, SlowConsumerDropsFramesAndCountsThem) {
  auto queue = std::make_shared<FrameQueue>(2, FrameQueue::Policy::kDropOldest);
  CaptureThread capture(std::make_unique<FakeSource>(60, 1ms), queue);
  const Consumed c = Consume(queue.get(), 8ms);
  EXPECT_EQ(c.last, FrameQueue::PopStatus::kClosed);
  EXPECT_TRUE(capture.finished());
  EXPECT_EQ(capture.end_reason(), "");
  EXPECT_EQ(capture.frames_read(), 60);
  EXPECT_GT(queue->dropped(), 10);
  EXPECT_EQ(static_cast<int>(c.indices.size()) + queue->dropped(), 60);
  EXPECT_LE(queue->max_depth(), 2u);
  for (size_t i = 1; i < c.indices.size(); ++i) EXPECT_GT(c.indices[i], c.indices[i - 1]);
  EXPECT_EQ(c.indices.back(), 59);  // the last frame is never dropped
}

// A recording read as fast as it is processed: nothing is lost.
TEST(CaptureThread, BlockingQueueLosesNoFrame) {
  auto queue = std::make_shared<FrameQueue>(3, FrameQueue::Policy::kBlock);
  CaptureThread capture(std::make_unique<FakeSource>(40, 0ms), queue);
  const Consumed c = Consume(queue.get(), 2ms);
  EXPECT_EQ(c.last, FrameQueue::PopStatus::kClosed);
  ASSERT_EQ(c.indices.size(), 40u);
  for (int i = 0; i < 40; ++i) EXPECT_EQ(c.indices[i], i);
  EXPECT_EQ(queue->dropped(), 0);
  EXPECT_LE(queue->max_depth(), 3u);
}

// The end of the input with a reason (a camera that reported an error) closes the queue.
TEST(CaptureThread, EndReasonIsKept) {
  auto queue = std::make_shared<FrameQueue>(2, FrameQueue::Policy::kBlock);
  CaptureThread capture(std::make_unique<FakeSource>(3, 0ms, "the device went away"), queue);
  const Consumed c = Consume(queue.get(), 0ms);
  EXPECT_EQ(c.indices.size(), 3u);
  EXPECT_EQ(c.last, FrameQueue::PopStatus::kClosed);
  EXPECT_EQ(capture.end_reason(), "the device went away");
}

// A camera that stops answering (unplugged, Read never returns): the consumer's wait times out
// instead of hanging, and stopping the capture does not wait for the device either.
TEST(CaptureThread, DeviceThatStopsAnsweringTimesOutAndDoesNotHang) {
  auto release = std::make_shared<std::atomic<bool>>(false);
  // Room for the three frames, however soon the consumer comes.
  auto queue = std::make_shared<FrameQueue>(4, FrameQueue::Policy::kDropOldest);
  const auto start = SteadyClock::now();
  {
    CaptureThread capture(std::make_unique<FakeSource>(3, 0ms, "", release), queue);
    CapturedFrame f;
    int frames = 0;
    while (queue->Pop(&f, 300ms) == FrameQueue::PopStatus::kFrame) ++frames;
    EXPECT_EQ(frames, 3);
    EXPECT_FALSE(capture.finished());
  }  // the destructor leaves the blocked thread behind
  EXPECT_LT(MsSince(start), 5000.0);
  *release = true;  // let the thread end before the test program does
  std::this_thread::sleep_for(20ms);
}

TEST(CaptureThread, StopEndsAProducerWaitingOnAFullQueue) {
  auto queue = std::make_shared<FrameQueue>(1, FrameQueue::Policy::kBlock);
  auto capture = std::make_unique<CaptureThread>(std::make_unique<FakeSource>(100, 0ms), queue);
  std::this_thread::sleep_for(20ms);  // the producer is now waiting
  capture->Stop();
  capture.reset();  // joins
  EXPECT_LE(queue->max_depth(), 1u);
}

TEST(Sources, DevicesAndFilesThatAreNotThereAreInputErrors) {
  try {
    OpenCamera("/dev/video_that_is_not_there", CameraOptions());
    FAIL() << "opened";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/video_that_is_not_there: no camera"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(OpenCamera("97", CameraOptions()), InputError);
  CameraOptions no_mode;
  no_mode.rate_hz = 0;
  EXPECT_THROW(OpenCamera("0", no_mode), InputError);
  EXPECT_THROW(OpenVideoFile("/nonexistent/video.avi", false), InputError);
}

// A paced recording is released at its frame rate, as a camera gives it.
TEST(Sources, PacedVideoComesAtItsFrameRate) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("pallet_capture_test_" + std::to_string(getpid()) + ".avi");
  {
    cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 50,
                           cv::Size(64, 32));
    if (!writer.isOpened()) GTEST_SKIP() << "this OpenCV cannot write MJPG video";
    for (int i = 0; i < 11; ++i) writer.write(cv::Mat(32, 64, CV_8UC3, cv::Scalar(i * 20)));
  }
  auto queue = std::make_shared<FrameQueue>(16, FrameQueue::Policy::kDropOldest);
  const auto start = SteadyClock::now();
  CaptureThread capture(OpenVideoFile(path.string(), true), queue);
  int frames = 0;
  CapturedFrame f;
  while (queue->Pop(&f, 2000ms) == FrameQueue::PopStatus::kFrame) ++frames;
  EXPECT_EQ(frames, 11);
  // Ten periods of 20 ms between the first frame and the last.
  EXPECT_GE(MsSince(start), 190.0);
  EXPECT_EQ(capture.end_reason(), "");
  std::filesystem::remove(path);
}

}  // namespace
