// The truck's path, end to end: `pallet locate --video DIR/video.avi --realtime` (a recording
// released at its frame rate, as the camera delivers it: decoded colour side-by-side raw frames,
// captured on their own thread, rectified and localised) run as a child process; from its JSON
// lines the latency from each frame's arrival to its line (median, spread, p99, max), the
// frames dropped and the queue's depth, and the child's peak memory. OpenCV's SGBM on the full
// rectified frame (the same frames, in this process) is the reference, measured in the same run.
//
//   build/bin/live_latency_table --video DIR [--side short|long] [--skip-frames N]
//
// DIR is what `pallet render SCENE --video DIR` writes (video.avi, rig.yaml, truth.jsonl).
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "../../src/core/statistics.h"
#include "pallet/core/status.h"
#include "pallet/core/stereo_rig.h"

namespace {

using SteadyClock = std::chrono::steady_clock;

double MsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

double Number(const std::string& line, const std::string& key) {
  const size_t at = line.find("\"" + key + "\": ");
  if (at == std::string::npos) return NAN;
  return std::strtod(line.c_str() + at + key.size() + 4, nullptr);
}

std::string Word(const std::string& line, const std::string& key) {
  const size_t at = line.find("\"" + key + "\": \"");
  if (at == std::string::npos) return "";
  const size_t begin = at + key.size() + 5;
  return line.substr(begin, line.find('"', begin) - begin);
}

struct Child {
  int exit_code = -1;
  double peak_rss_mb = 0;
  double wall_s = 0;
};

Child Run(const std::vector<std::string>& argv) {
  const auto start = SteadyClock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::_Exit(127);
  }
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  Child c;
  c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  c.peak_rss_mb = usage.ru_maxrss / 1024.0;
  c.wall_s = MsSince(start) / 1000.0;
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir, side = "short";
  int skip = 10;  // warm-up frames left out of the latency figures
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--video") {
      dir = argv[i + 1];
    } else if (key == "--side") {
      side = argv[i + 1];
    } else if (key == "--skip-frames") {
      skip = std::atoi(argv[i + 1]);
    } else {
      std::cerr << "unknown option " << key << "\n";
      return 2;
    }
  }
  if (dir.empty()) {
    std::cerr << "usage: live_latency_table --video DIR [--side short|long] [--skip-frames N]\n";
    return 2;
  }
  // The program beside this one.
  char self[4096] = {};
  if (readlink("/proc/self/exe", self, sizeof(self) - 1) <= 0) return 1;
  const std::string pallet = std::string(self).substr(0, std::string(self).rfind('/')) + "/pallet";
  const std::string jsonl = dir + "/latency_run.jsonl";

  // The truck's path, at the recording's frame rate.
  const Child child = Run({pallet, "locate", "--rig", dir + "/rig.yaml", "--video",
                           dir + "/video.avi", "--realtime", "--side", side, "--json", jsonl});
  std::vector<double> latency, total;
  int frames = 0, found = 0, dropped = 0, max_depth = 0, depth_over_1 = 0;
  std::ifstream lines(jsonl);
  for (std::string line; std::getline(lines, line);) {
    if (line.find("\"summary\": {") != std::string::npos) {
      dropped = static_cast<int>(Number(line, "dropped"));
      max_depth = static_cast<int>(Number(line, "max_queue_depth"));
      continue;
    }
    const int index = static_cast<int>(Number(line, "index"));
    ++frames;
    found += Word(line, "status") == "found" ? 1 : 0;
    depth_over_1 += Number(line, "queue_depth") > 1 ? 1 : 0;
    if (index < skip) continue;
    latency.push_back(Number(line, "latency_ms"));
    total.push_back(Number(line, "total"));
  }

  // OpenCV's SGBM on the full rectified frame, the same recording, in this process.
  const pallet::StereoRig rig = pallet::ReadStereoRig(dir + "/rig.yaml");
  const pallet::Rectification rect = rig.ComputeRectification();
  cv::Mat lx, ly, rx, ry;
  cv::initUndistortRectifyMap(rig.left.K, rig.left.distortion, rect.R1, rect.P1, rig.image_size,
                              CV_32FC1, lx, ly);
  cv::initUndistortRectifyMap(rig.right.K, rig.right.distortion, rect.R2, rect.P2, rig.image_size,
                              CV_32FC1, rx, ry);
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 128, 5, 8 * 25, 32 * 25, 1, 63, 10, 100,
                                                        1, cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::VideoCapture video(dir + "/video.avi");
  std::vector<double> sgbm_ms;
  cv::Mat frame, grey, left, right, disparity;
  for (int i = 0; i < 12 && video.read(frame); ++i) {
    const auto start = SteadyClock::now();
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    const int w = grey.cols / 2;
    cv::remap(grey.colRange(0, w), left, lx, ly, cv::INTER_LINEAR);
    cv::remap(grey.colRange(w, 2 * w), right, rx, ry, cv::INTER_LINEAR);
    sgbm->compute(left, right, disparity);
    if (i >= 2) sgbm_ms.push_back(MsSince(start));
  }

  const double fps = cv::VideoCapture(dir + "/video.avi").get(cv::CAP_PROP_FPS);
  std::printf("live_latency_table --video %s --side %s (frames %d on, warm)\n", dir.c_str(),
              side.c_str(), skip);
  std::printf("  input: %dx%d side by side at %.0f Hz (frame period %.1f ms), exit %d\n",
              rig.image_size.width * 2, rig.image_size.height, fps, 1000.0 / fps, child.exit_code);
  std::printf(
      "  frames localised %d, found %d, dropped %d, queue depth max %d (lines with > 1 "
      "waiting: %d)\n",
      frames, found, dropped, max_depth, depth_over_1);
  std::printf(
      "  latency arrival -> JSON line: median %.1f ms, p10 %.1f, p90 %.1f, p99 %.1f, max "
      "%.1f (n %zu)\n",
      pallet::Percentile(latency, 0.5), pallet::Percentile(latency, 0.1),
      pallet::Percentile(latency, 0.9), pallet::Percentile(latency, 0.99),
      pallet::Percentile(latency, 1.0), latency.size());
  std::printf("  localizer timing_ms.total: median %.1f ms, p90 %.1f\n",
              pallet::Percentile(total, 0.5), pallet::Percentile(total, 0.9));
  std::printf("  peak memory of the program %.0f MB; wall %.1f s\n", child.peak_rss_mb,
              child.wall_s);
  std::printf(
      "  reference, OpenCV SGBM (3-way, 128 disparities) on the full rectified frame with "
      "its grey conversion and remap: median %.1f ms, p10 %.1f, p90 %.1f (n %zu)\n",
      pallet::Percentile(sgbm_ms, 0.5), pallet::Percentile(sgbm_ms, 0.1),
      pallet::Percentile(sgbm_ms, 0.9), sgbm_ms.size());
  return child.exit_code == 0 ? 0 : 1;
}
