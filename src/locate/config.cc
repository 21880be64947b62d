// The configuration file of `pallet locate`: every option of LocateConfig by its dotted name
// (options_table.inc, generated from the headers by scripts/gen_options_table.py).
#include "pallet/locate/config.h"

#include <stdexcept>

#include "pallet/core/error.h"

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
  LocateConfig copy = config;
  return ListFields(FieldsOf(copy));
}

std::vector<OptionInfo> ChangedOptions(const LocateConfig& config) {
  LocateConfig copy = config, defaults;
  return ChangedFields(FieldsOf(copy), FieldsOf(defaults));
}

std::string ConfigJson(const LocateConfig& config, const std::string& file) {
  LocateConfig copy = config, defaults;
  return FieldsJson(FieldsOf(copy), FieldsOf(defaults), file);
}

std::string ConfigYaml(const LocateConfig& config) {
  LocateConfig copy = config;
  return FieldsYaml(FieldsOf(copy),
                    "# pallet locate --config: every option with its value, unit and meaning (the "
                    "comments\n# above each key come from the options' headers). Keep only the "
                    "keys you change.\n");
}

LocateConfig ParseLocateConfig(const std::string& text, const std::string& source,
                               const LocateConfig& base) {
  LocateConfig config = base;
  ParseFields(text, source, FieldsOf(config));
  try {
    config.Check();
  } catch (const std::invalid_argument& e) {
    throw InputError(source + ": the options do not hold together: " + e.what());
  }
  return config;
}

LocateConfig ReadLocateConfig(const std::string& path, const LocateConfig& base) {
  return ParseLocateConfig(ReadOptionsFile(path), path, base);
}

}  // namespace pallet
