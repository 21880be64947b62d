#pragma once

// The programs' configuration files (`pallet locate --config`, `pallet rack --config`,
// `pallet check-volume --config`): the options of a configuration by dotted name, listed,
// written as a commented YAML file, recorded as JSON and read back. Each configuration lists
// its fields (a table generated from its options' headers by scripts/gen_options_table.py);
// the rest is the same for all of them.
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include <opencv2/core/types.hpp>

#include "pallet/core/error.h"
#include "pallet/stereo/disparity.h"

namespace pallet {

// One option: its dotted name ("localizer.stereo.disparity.block_size_px"), its kind ("number",
// "integer", "bool", one of the words of an enumeration, "rect" [x, y, width, height]), the
// unit its name carries (mm, px, deg, ...; empty for a count, a share or a switch), its value as
// the file writes it, and the header's comment on it.
struct OptionInfo {
  std::string name;
  std::string kind;
  std::string unit;
  std::string value;
  std::string help;
};

// Where one option of a configuration lives: its dotted name, the header's comment on it and
// its field.
struct OptionField {
  const char* name;
  const char* help;
  std::variant<double*, int*, bool*, DisparityOptions::Matcher*, cv::Rect*> value;
};
using OptionFields = std::vector<OptionField>;

// Every option, in the order of the fields.
std::vector<OptionInfo> ListFields(const OptionFields& fields);

// The options of `now` whose value differs from `defaults` (the same configuration's fields
// of a default-made one, in the same order).
std::vector<OptionInfo> ChangedFields(const OptionFields& now, const OptionFields& defaults);

// {"file": path or null, "changed": {dotted name: value, ...}} with the options that differ.
std::string FieldsJson(const OptionFields& now, const OptionFields& defaults,
                       const std::string& file);

// A configuration file setting every option to its value, each with its unit, kind and
// comment, after `title` (comment lines, each starting with "# ").
std::string FieldsYaml(const OptionFields& fields, const std::string& title);

// Sets the fields that a YAML file of nested maps names; an empty file sets none. A key that is
// not an option, a value of the wrong kind (a number for an integer option that is not whole, a
// word for a number) is an InputError naming `source`, the line and the key.
void ParseFields(const std::string& text, const std::string& source, const OptionFields& fields);

// A configuration file's text (an InputError where it cannot be read, is not a regular file or
// is too large for a hand-edited one).
std::string ReadOptionsFile(const std::string& path);

// A configuration's functions from its table, `fields_of(Config&)` (what config.h and
// rack/config.h declare for theirs).
namespace options_file {

template <typename Config, typename FieldsOf>
std::vector<OptionInfo> List(const Config& config, FieldsOf fields_of) {
  Config copy = config;
  return ListFields(fields_of(copy));
}

template <typename Config, typename FieldsOf>
std::vector<OptionInfo> Changed(const Config& config, FieldsOf fields_of) {
  Config copy = config, defaults;
  return ChangedFields(fields_of(copy), fields_of(defaults));
}

template <typename Config, typename FieldsOf>
std::string Json(const Config& config, const std::string& file, FieldsOf fields_of) {
  Config copy = config, defaults;
  return FieldsJson(fields_of(copy), fields_of(defaults), file);
}

template <typename Config, typename FieldsOf>
std::string Yaml(const Config& config, const std::string& title, FieldsOf fields_of) {
  Config copy = config;
  return FieldsYaml(fields_of(copy), title);
}

// Reads `text` over `base`; options that Check() rejects are an InputError naming `source`.
template <typename Config, typename FieldsOf>
Config Parse(const std::string& text, const std::string& source, const Config& base,
             FieldsOf fields_of) {
  Config config = base;
  ParseFields(text, source, fields_of(config));
  try {
    config.Check();
  } catch (const std::invalid_argument& e) {
    throw InputError(source + ": the options do not hold together: " + e.what());
  }
  return config;
}

}  // namespace options_file
}  // namespace pallet
