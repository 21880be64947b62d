#pragma once

// The library's clock for StageTimings and latencies (internal).
#include <chrono>

namespace pallet {

using SteadyClock = std::chrono::steady_clock;

// Wall-clock milliseconds since `start`, for StageTimings.
inline double MsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

}  // namespace pallet
