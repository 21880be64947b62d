#pragma once

#include <string>
#include <utility>
#include <vector>

namespace pallet {

// The outcome of a frame, as the product reports it (SPEC §1). Expected failures are values,
// not exceptions.
enum class Status {
  kFound,            // a pallet was found and its pose estimated
  kNoPallet,         // nothing that passes as a pallet face with two pockets
  kPocketBlocked,    // a face whose pocket is not open (message says which)
  kOutsideEnvelope,  // a pallet, but beyond the operating envelope
  kLowConfidence,    // an estimate too uncertain to act on
  kBadInput,         // the input cannot be used (sizes, calibration, files, non-finite values)
  kNoRack,           // `pallet rack`: no beam face where the rack's front beam is looked for
};

// "found", "no_pallet", "pocket_blocked", "outside_envelope", "low_confidence", "bad_input",
// "no_rack".
const char* ToString(Status status);

// Wall-clock milliseconds per named stage, in the order they ran.
struct StageTimings {
  std::vector<std::pair<std::string, double>> stages_ms;
  void Add(const std::string& stage, double ms) { stages_ms.emplace_back(stage, ms); }
  double TotalMs() const {
    double total = 0.0;
    for (const auto& stage : stages_ms) total += stage.second;
    return total;
  }
};

}  // namespace pallet
