#pragma once

// Internal to the evaluation harness: the plots of a run.
#include <string>
#include <vector>

#include "pallet/eval/evaluation.h"

namespace pallet::internal {

// Writes the plots of `results` into `directory` (which exists) and returns their file names.
std::vector<std::string> WriteEvaluationPlots(const std::vector<EvaluationResult>& results,
                                              const std::string& directory);

// "short" or "long" groups of a result, for tables and plots per side.
inline bool IsAccuracyRecord(const FrameRecord& r) {
  return r.Found() && r.truth_present && r.expected == Status::kFound;
}

}  // namespace pallet::internal
