#pragma once

#include <exception>
#include <functional>

#include <opencv2/core/utility.hpp>

namespace pallet {

// Runs `first` and `second` side by side (on two threads where there are). An exception thrown by
// either is caught on its thread and rethrown here once both have finished (the first's first).
inline void SideBySide(const std::function<void()>& first, const std::function<void()>& second) {
  std::exception_ptr errors[2];
  cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      try {
        (i == 0 ? first : second)();
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  });
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
}

}  // namespace pallet
