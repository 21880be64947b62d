// The configuration file of `pallet locate`: every option of LocateConfig by its dotted name
// (options_table.inc, generated from the headers by scripts/gen_options_table.py).
#include "pallet/locate/config.h"

namespace pallet {
namespace {

OptionFields FieldsOf(LocateConfig& c) {
  OptionFields fields;
#define OPTION(path, help) fields.push_back({#path, help, &c.path});
#include "options_table.inc"
#undef OPTION
  return fields;
}

}  // namespace

void LocateConfig::Check() const {
  localizer.Check();
  pose_filter.Check();
}

std::vector<OptionInfo> ListOptions(const LocateConfig& config) {
  return options_file::List(config, FieldsOf);
}

std::vector<OptionInfo> ChangedOptions(const LocateConfig& config) {
  return options_file::Changed(config, FieldsOf);
}

std::string ConfigJson(const LocateConfig& config, const std::string& file) {
  return options_file::Json(config, file, FieldsOf);
}

std::string ConfigYaml(const LocateConfig& config) {
  return options_file::Yaml(
      config,
      "# pallet locate --config: every option with its value, unit and meaning (the "
      "comments\n# above each key come from the options' headers). Keep only the "
      "keys you change.\n",
      FieldsOf);
}

LocateConfig ParseLocateConfig(const std::string& text, const std::string& source,
                               const LocateConfig& base) {
  return options_file::Parse(text, source, base, FieldsOf);
}

LocateConfig ReadLocateConfig(const std::string& path, const LocateConfig& base) {
  return ParseLocateConfig(ReadOptionsFile(path), path, base);
}

}  // namespace pallet
