#pragma once

// Internal to the evaluation harness: the plots of a run.
#include <string>
#include <vector>

#include "pallet/eval/evaluation.h"

namespace pallet::internal {

// Writes the plots of `results` into `directory` (which exists) and returns their file names.
std::vector<std::string> WriteEvaluationPlots(const std::vector<EvaluationResult>& results,
                                              const std::string& directory);

inline bool IsAccuracyRecord(const FrameRecord& r) { return r.CountsForAccuracy(); }

}  // namespace pallet::internal
