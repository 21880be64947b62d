#pragma once

// Internal: reading hand-edited YAML files (scenes, suites) key by key, so that every error names
// the file, the line, the key and what is wrong. Used by the library's parsers only.
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "pallet/core/error.h"

namespace pallet::internal {

// The text of a file; `what` names the kind of file in the error ("scene file").
std::string ReadTextFile(const std::string& path, const std::string& what);

// YAML text to a node; InputError naming the source, the line and the column when it is not YAML.
YAML::Node ParseYamlText(const std::string& text, const std::string& source);

class YamlReader {
 public:
  YamlReader(std::string source, std::string directory)
      : source_(std::move(source)), directory_(std::move(directory)) {}

  const std::string& source() const { return source_; }
  const std::string& directory() const { return directory_; }

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key,
                         const std::string& what) const {
    std::ostringstream message;
    message << source_;
    if (node && node.Mark().line >= 0) {
      message << ":" << node.Mark().line + 1 << ":" << node.Mark().column + 1;
    }
    message << ": key '" << key << "': " << what;
    throw InputError(message.str());
  }

  [[noreturn]] void Missing(const YAML::Node& map, const std::string& key) const {
    std::ostringstream message;
    message << source_;
    if (map && map.Mark().line >= 0)
      message << ":" << map.Mark().line + 1 << ":" << map.Mark().column + 1;
    message << ": key '" << key << "' is missing";
    throw InputError(message.str());
  }

  void RequireMap(const YAML::Node& node, const std::string& key) const {
    if (!node.IsMap()) Fail(node, key, "expected a map of keys");
  }

  // Rejects keys that are not in `allowed`.
  void CheckKeys(const YAML::Node& map, const std::string& path,
                 const std::set<std::string>& allowed) const {
    RequireMap(map, path.empty() ? "(top level)" : path);
    std::set<std::string> seen;
    for (const auto& entry : map) {
      const std::string key = entry.first.Scalar();
      if (!seen.insert(key).second) Fail(entry.first, Join(path, key), "the key appears twice");
      if (!allowed.count(key)) {
        std::string known;
        for (const std::string& k : allowed) known += (known.empty() ? "" : ", ") + k;
        Fail(entry.first, Join(path, key), "unknown key (known here: " + known + ")");
      }
    }
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  double Number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "expected a number");
    double value = 0.0;
    try {
      value = node.as<double>();
    } catch (const YAML::Exception&) {
      Fail(node, key, "expected a number, got '" + node.Scalar() + "'");
    }
    if (!std::isfinite(value))
      Fail(node, key, "the number is not finite ('" + node.Scalar() + "')");
    return value;
  }

  double Positive(const YAML::Node& node, const std::string& key) const {
    const double value = Number(node, key);
    if (value <= 0.0) Fail(node, key, "must be positive, got " + node.Scalar());
    return value;
  }

  double NonNegative(const YAML::Node& node, const std::string& key) const {
    const double value = Number(node, key);
    if (value < 0.0) Fail(node, key, "must not be negative, got " + node.Scalar());
    return value;
  }

  int Integer(const YAML::Node& node, const std::string& key) const {
    const double value = Number(node, key);
    if (value != std::floor(value) || std::abs(value) > 1e9) {
      Fail(node, key, "expected an integer, got " + node.Scalar());
    }
    return static_cast<int>(value);
  }

  bool Bool(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "expected true or false");
    try {
      return node.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(node, key, "expected true or false, got '" + node.Scalar() + "'");
    }
  }

  std::string String(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "expected a string");
    return node.Scalar();
  }

  std::vector<double> Numbers(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence()) Fail(node, key, "expected a list of numbers");
    std::vector<double> values;
    for (size_t i = 0; i < node.size(); ++i) {
      values.push_back(Number(node[i], key + "[" + std::to_string(i) + "]"));
    }
    return values;
  }

  Eigen::Vector3d Vector3(const YAML::Node& node, const std::string& key) const {
    const std::vector<double> v = Numbers(node, key);
    if (v.size() != 3)
      Fail(node, key, "expected a list of 3 numbers, got " + std::to_string(v.size()));
    return {v[0], v[1], v[2]};
  }

  // A path relative to the scene file.
  std::string Path(const YAML::Node& node, const std::string& key) const {
    const std::filesystem::path path(String(node, key));
    return path.is_absolute()
               ? path.string()
               : (std::filesystem::path(directory_) / path).lexically_normal().string();
  }

 private:
  std::string source_;
  std::string directory_;
};

}  // namespace pallet::internal
