// The configuration files' machinery (options_file.h): listing, writing, recording and reading
// a configuration's options by their dotted names.
#include "pallet/locate/options_file.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "../core/json_writer.h"
#include "../core/yaml_reader.h"
#include "pallet/core/error.h"

namespace pallet {
namespace {

using Matcher = DisparityOptions::Matcher;

struct MatcherName {
  Matcher matcher;
  const char* name;
};
constexpr MatcherName kMatchers[] = {{Matcher::kGradientSad, "gradient_sad"},
                                     {Matcher::kBlockMatching, "block_matching"},
                                     {Matcher::kSemiGlobal, "semi_global"}};

// The unit an option's name ends in; empty for counts, shares, ratios and switches.
std::string UnitOf(const std::string& name) {
  static const std::pair<const char*, const char*> kSuffixes[] = {
      {"_grey_per_px", "grey levels (8-bit) per px"},
      {"_sobel_per_px", "3x3 Sobel response (8 per grey level) per px"},
      {"_per_block_px", "per pixel of the block"},
      {"_mm", "mm"},
      {"_px", "px"},
      {"_deg", "deg"},
      {"_percent", "%"},
      {"_grey", "grey levels (8-bit)"},
      {"_sigmas", "standard deviations"},
      {"_chi_square", "chi-square (6 degrees of freedom)"},
  };
  for (const auto& [suffix, unit] : kSuffixes) {
    const std::string s(suffix);
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0) {
      return unit;
    }
  }
  return "";
}

// The shortest text that reads back as the same double.
std::string NumberText(double value) {
  char text[64];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(text, sizeof(text), "%.*g", precision, value);
    if (std::strtod(text, nullptr) == value) break;
  }
  return text;
}

std::string ValueText(double v) { return NumberText(v); }
std::string ValueText(int v) { return std::to_string(v); }
std::string ValueText(bool v) { return v ? "true" : "false"; }
std::string ValueText(Matcher v) {
  for (const MatcherName& m : kMatchers) {
    if (m.matcher == v) return m.name;
  }
  return "unknown";
}
std::string ValueText(const cv::Rect& r) {
  return "[" + std::to_string(r.x) + ", " + std::to_string(r.y) + ", " + std::to_string(r.width) +
         ", " + std::to_string(r.height) + "]";
}

std::string KindOf(double) { return "number"; }
std::string KindOf(int) { return "integer"; }
std::string KindOf(bool) { return "bool"; }
std::string KindOf(Matcher) {
  std::string kind;
  for (const MatcherName& m : kMatchers) kind += (kind.empty() ? "" : " | ") + std::string(m.name);
  return kind;
}
std::string KindOf(const cv::Rect&) { return "rect [x, y, width, height]"; }

// Writes a field's value as JSON.
struct JsonValue {
  JsonWriter* json;
  void operator()(const double* v) const { json->Value(*v); }
  void operator()(const int* v) const { json->Value(*v); }
  void operator()(const bool* v) const { json->Value(*v); }
  void operator()(const Matcher* v) const { json->Value(ValueText(*v)); }
  void operator()(const cv::Rect* r) const {
    json->Numbers({static_cast<double>(r->x), static_cast<double>(r->y),
                   static_cast<double>(r->width), static_cast<double>(r->height)});
  }
};

// Sets the options the file names.
struct Setter {
  const internal::YamlReader& reader;
  std::map<std::string, YAML::Node>* leaves;  // by dotted name; what is set is taken out

  void operator()(const OptionField& field) const {
    const auto it = leaves->find(field.name);
    if (it == leaves->end()) return;
    std::visit([&](auto* value) { Set(it->second, field.name, value); }, field.value);
    leaves->erase(it);
  }
  void Set(const YAML::Node& n, const std::string& key, double* v) const {
    *v = reader.Number(n, key);
  }
  void Set(const YAML::Node& n, const std::string& key, int* v) const {
    *v = reader.Integer(n, key);
  }
  void Set(const YAML::Node& n, const std::string& key, bool* v) const { *v = reader.Bool(n, key); }
  void Set(const YAML::Node& n, const std::string& key, Matcher* v) const {
    const std::string word = reader.String(n, key);
    for (const MatcherName& m : kMatchers) {
      if (word == m.name) {
        *v = m.matcher;
        return;
      }
    }
    reader.Fail(n, key, "expected one of " + KindOf(*v) + ", got '" + word + "'");
  }
  void Set(const YAML::Node& n, const std::string& key, cv::Rect* v) const {
    const std::vector<double> xywh = reader.Numbers(n, key);
    if (xywh.size() != 4) reader.Fail(n, key, "expected [x, y, width, height]");
    int values[4];
    for (int i = 0; i < 4; ++i) {
      if (xywh[i] != std::floor(xywh[i]) || std::abs(xywh[i]) > 1e6) {
        reader.Fail(n, key, "expected whole pixels");
      }
      values[i] = static_cast<int>(xywh[i]);
    }
    *v = cv::Rect(values[0], values[1], values[2], values[3]);
  }
};

// The file's scalars and lists by dotted name (maps are nesting).
void Flatten(const internal::YamlReader& reader, const YAML::Node& node, const std::string& path,
             std::map<std::string, YAML::Node>* leaves) {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& entry : node) {
      const std::string key = entry.first.Scalar();
      const std::string name = internal::YamlReader::Join(path, key);
      if (!seen.insert(key).second) reader.Fail(entry.first, name, "the key appears twice");
      if (entry.second.IsNull()) reader.Fail(entry.first, name, "has no value");
      Flatten(reader, entry.second, name, leaves);
    }
    return;
  }
  if (path.empty()) reader.Fail(node, "(top level)", "expected a map of keys");
  (*leaves)[path] = node;
}

}  // namespace

std::vector<OptionInfo> ListFields(const OptionFields& fields) {
  std::vector<OptionInfo> out;
  out.reserve(fields.size());
  for (const OptionField& f : fields) {
    std::visit(
        [&](const auto* value) {
          out.push_back({f.name, KindOf(*value), UnitOf(f.name), ValueText(*value), f.help});
        },
        f.value);
  }
  return out;
}

std::vector<OptionInfo> ChangedFields(const OptionFields& now, const OptionFields& defaults) {
  const std::vector<OptionInfo> values = ListFields(now);
  const std::vector<OptionInfo> default_values = ListFields(defaults);
  std::vector<OptionInfo> changed;
  for (size_t i = 0; i < values.size() && i < default_values.size(); ++i) {
    if (values[i].value != default_values[i].value) changed.push_back(values[i]);
  }
  return changed;
}

std::string FieldsJson(const OptionFields& now, const OptionFields& defaults,
                       const std::string& file) {
  std::set<std::string> names;
  for (const OptionInfo& o : ChangedFields(now, defaults)) names.insert(o.name);
  JsonWriter json;
  json.BeginObject().Key("file");
  if (file.empty()) {
    json.Null();
  } else {
    json.Value(file);
  }
  json.Key("changed").BeginObject();
  for (const OptionField& f : now) {
    if (!names.count(f.name)) continue;
    json.Key(f.name);
    std::visit(JsonValue{&json}, f.value);
  }
  json.EndObject().EndObject();
  return json.str();
}

std::string FieldsYaml(const OptionFields& fields, const std::string& title) {
  std::ostringstream out;
  out << title;
  std::vector<std::string> open;  // the nesting of the previous key
  for (const OptionInfo& o : ListFields(fields)) {
    std::vector<std::string> parts;
    std::stringstream name(o.name);
    for (std::string part; std::getline(name, part, '.');) parts.push_back(part);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) {
      ++common;
    }
    for (size_t level = common; level + 1 < parts.size(); ++level) {
      out << std::string(2 * level, ' ') << parts[level] << ":\n";
    }
    open.assign(parts.begin(), parts.end() - 1);
    const std::string indent(2 * (parts.size() - 1), ' ');
    if (!o.help.empty()) {
      // The comment wrapped at about 96 columns.
      std::stringstream words(o.help);
      std::string line, word;
      while (words >> word) {
        if (!line.empty() && indent.size() + 2 + line.size() + 1 + word.size() > 96) {
          out << indent << "# " << line << "\n";
          line.clear();
        }
        line += (line.empty() ? "" : " ") + word;
      }
      if (!line.empty()) out << indent << "# " << line << "\n";
    }
    out << indent << parts.back() << ": " << o.value << "  # " << o.kind
        << (o.unit.empty() ? "" : ", " + o.unit) << "\n";
  }
  return out.str();
}

void ParseFields(const std::string& text, const std::string& source, const OptionFields& fields) {
  const YAML::Node root = internal::ParseYamlText(text, source);
  const internal::YamlReader reader(source, "");
  if (!root || root.IsNull()) return;  // an empty file changes nothing
  std::map<std::string, YAML::Node> leaves;
  Flatten(reader, root, "", &leaves);
  const Setter setter{reader, &leaves};
  for (const OptionField& field : fields) setter(field);
  if (!leaves.empty()) {
    // The first unknown key in the file; the options known where it went astray.
    auto first = leaves.begin();
    for (auto it = leaves.begin(); it != leaves.end(); ++it) {
      if (it->second.Mark().line < first->second.Mark().line) first = it;
    }
    const std::string& name = first->first;
    std::set<std::string> known;
    std::string prefix;
    for (const OptionInfo& o : ListFields(fields)) {
      if (o.name.compare(0, name.size() + 1, name + ".") == 0) {
        reader.Fail(first->second, name, "holds options: expected a map of keys");
      }
    }
    // The longest dotted prefix of the key that options share.
    for (size_t dot = name.find('.'); dot != std::string::npos; dot = name.find('.', dot + 1)) {
      const std::string candidate = name.substr(0, dot + 1);
      bool any = false;
      for (const OptionInfo& o : ListFields(fields))
        any |= o.name.compare(0, candidate.size(), candidate) == 0;
      if (!any) break;
      prefix = candidate;
    }
    for (const OptionInfo& o : ListFields(fields)) {
      if (o.name.compare(0, prefix.size(), prefix) != 0) continue;
      const std::string rest = o.name.substr(prefix.size());
      known.insert(rest.substr(0, rest.find('.')));
    }
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    reader.Fail(first->second, name,
                "not an option (known " +
                    (prefix.empty() ? std::string("at the top level")
                                    : "under '" + prefix.substr(0, prefix.size() - 1) + "'") +
                    ": " + list + ")");
  }
}

std::string ReadOptionsFile(const std::string& path) {
  return internal::ReadTextFile(path, "configuration file");
}

}  // namespace pallet
