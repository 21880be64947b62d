// The configuration file of `pallet rack` and `pallet check-volume`: every option of RackConfig
// by its dotted name (options_table.inc, generated from the headers by
// scripts/gen_options_table.py --rack).
#include "pallet/rack/config.h"

#include <stdexcept>

#include "pallet/core/error.h"

namespace pallet {
namespace {

OptionFields FieldsOf(RackConfig& c) {
  OptionFields fields;
#define OPTION(path, help) fields.push_back({#path, help, &c.path});
#include "options_table.inc"
#undef OPTION
  return fields;
}

}  // namespace

void RackConfig::Check() const { volume.Check(); }

std::vector<OptionInfo> ListOptions(const RackConfig& config) {
  RackConfig copy = config;
  return ListFields(FieldsOf(copy));
}

std::vector<OptionInfo> ChangedOptions(const RackConfig& config) {
  RackConfig copy = config, defaults;
  return ChangedFields(FieldsOf(copy), FieldsOf(defaults));
}

std::string ConfigJson(const RackConfig& config, const std::string& file) {
  RackConfig copy = config, defaults;
  return FieldsJson(FieldsOf(copy), FieldsOf(defaults), file);
}

std::string ConfigYaml(const RackConfig& config) {
  RackConfig copy = config;
  return FieldsYaml(FieldsOf(copy),
                    "# pallet rack --config / pallet check-volume --config: every option with its "
                    "value, unit\n# and meaning (the comments above each key come from the "
                    "options' headers); `rack`\n# reads volume.beam. Keep only the keys you "
                    "change.\n");
}

RackConfig ParseRackConfig(const std::string& text, const std::string& source,
                           const RackConfig& base) {
  RackConfig config = base;
  ParseFields(text, source, FieldsOf(config));
  try {
    config.Check();
  } catch (const std::invalid_argument& e) {
    throw InputError(source + ": the options do not hold together: " + e.what());
  }
  return config;
}

RackConfig ReadRackConfig(const std::string& path, const RackConfig& base) {
  return ParseRackConfig(ReadOptionsFile(path), path, base);
}

}  // namespace pallet
