#pragma once

// The configuration file of `pallet rack` and `pallet check-volume`: every option of the volume
// check, the beam's among them, by its dotted name, as `pallet locate --config` takes the
// localizer's (pallet/locate/config.h):
//
//   volume:
//     beam: {hidden_min_zncc: 0.3, stereo: {disparity: {block_size_px: 11}}}
//     right_view_check: false
//
// `pallet rack` uses volume.beam. Where the beam's edge is expected comes from the command line
// (--expect-mm), not the file. An unknown key, a bad value or options that Check() rejects are
// an InputError naming the file, the line and the key.
#include <string>
#include <vector>

#include "pallet/locate/options_file.h"
#include "pallet/rack/volume.h"

namespace pallet {

struct RackConfig {
  VolumeOptions volume;
  void Check() const;  // throws std::invalid_argument
};

// Every option of `config`, in the order of the structs; those that differ from the defaults.
std::vector<OptionInfo> ListOptions(const RackConfig& config);
std::vector<OptionInfo> ChangedOptions(const RackConfig& config);

// What `pallet config --defaults --rack` prints: every option with its value, unit and meaning.
std::string ConfigYaml(const RackConfig& config);

// As the JSON output records it: {"file": path or null, "changed": {dotted name: value, ...}}.
std::string ConfigJson(const RackConfig& config, const std::string& file);

// Reads a configuration file over `base`; `source` names it in errors.
RackConfig ParseRackConfig(const std::string& text, const std::string& source,
                           const RackConfig& base = RackConfig());
RackConfig ReadRackConfig(const std::string& path, const RackConfig& base = RackConfig());

}  // namespace pallet
