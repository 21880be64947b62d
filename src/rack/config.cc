// The configuration file of `pallet rack` and `pallet check-volume`: every option of RackConfig
// by its dotted name (options_table.inc, generated from the headers by
// scripts/gen_options_table.py --rack).
#include "pallet/rack/config.h"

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
  return options_file::List(config, FieldsOf);
}

std::vector<OptionInfo> ChangedOptions(const RackConfig& config) {
  return options_file::Changed(config, FieldsOf);
}

std::string ConfigJson(const RackConfig& config, const std::string& file) {
  return options_file::Json(config, file, FieldsOf);
}

std::string ConfigYaml(const RackConfig& config) {
  return options_file::Yaml(
      config,
      "# pallet rack --config / pallet check-volume --config: every option with its "
      "value, unit\n# and meaning (the comments above each key come from the "
      "options' headers); `rack`\n# reads volume.beam. Keep only the keys you "
      "change.\n",
      FieldsOf);
}

RackConfig ParseRackConfig(const std::string& text, const std::string& source,
                           const RackConfig& base) {
  return options_file::Parse(text, source, base, FieldsOf);
}

RackConfig ReadRackConfig(const std::string& path, const RackConfig& base) {
  return ParseRackConfig(ReadOptionsFile(path), path, base);
}

}  // namespace pallet
