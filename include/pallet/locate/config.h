#pragma once

#include <string>
#include <vector>

#include "pallet/locate/localizer.h"
#include "pallet/locate/options_file.h"
#include "pallet/locate/pose_filter.h"

namespace pallet {

// Everything `pallet locate` can be configured with: the localizer's options (every stage's)
// and the temporal filter's. A configuration file is YAML with the same nesting as the structs:
//
//   localizer:
//     stereo:
//       disparity: {matcher: block_matching, block_size_px: 11}
//     min_found_score: 0.6
//   pose_filter: {max_frames: 20}
//
// A key that is not an option, a value of the wrong kind (a number for an integer option that is
// not whole, a word for a number) or a set of values that Check() rejects is an InputError that
// names the file, the line and the key. Options the file does not name keep their defaults.
struct LocateConfig {
  LocalizerOptions localizer;
  PoseFilterOptions pose_filter;
  void Check() const;  // throws std::invalid_argument
};

// Every option of `config`, in the order of the structs.
std::vector<OptionInfo> ListOptions(const LocateConfig& config = LocateConfig());

// The options of `config` whose value differs from the default.
std::vector<OptionInfo> ChangedOptions(const LocateConfig& config);

// A configuration file that sets every option to its value in `config`, each with its unit,
// kind and comment: what `pallet config --defaults` prints, and a starting point for a user.
std::string ConfigYaml(const LocateConfig& config = LocateConfig());

// The configuration as the JSON output records it: {"file": path or null, "changed": {dotted name:
// value, ...}} with only the options that differ from their defaults.
std::string ConfigJson(const LocateConfig& config, const std::string& file);

// Reads a configuration file over `base` (see LocateConfig); `source` names it in errors.
LocateConfig ParseLocateConfig(const std::string& text, const std::string& source,
                               const LocateConfig& base = LocateConfig());
LocateConfig ReadLocateConfig(const std::string& path, const LocateConfig& base = LocateConfig());

}  // namespace pallet
