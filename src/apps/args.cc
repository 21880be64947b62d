#include "args.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "pallet/core/error.h"

namespace pallet::apps {

ArgParser::ArgParser(const std::vector<std::string>& args,
                     const std::vector<std::string>& value_options,
                     const std::vector<std::string>& flag_options) {
  auto contains = [](const std::vector<std::string>& list, const std::string& name) {
    return std::find(list.begin(), list.end(), name) != list.end();
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg.rfind("--", 0) != 0 || arg.size() == 2) {
      positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    std::optional<std::string> inline_value;
    if (const size_t eq = name.find('='); eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (contains(flag_options, name) && !inline_value) {
      values_[name] = "1";
    } else if (contains(value_options, name)) {
      if (inline_value) {
        values_[name] = *inline_value;
      } else if (i + 1 < args.size()) {
        values_[name] = args[++i];
      } else {
        throw std::invalid_argument("option --" + name + " needs a value");
      }
    } else {
      throw std::invalid_argument("unknown option --" + name);
    }
  }
}

std::string ArgParser::Get(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) throw std::invalid_argument("option --" + name + " is required");
  return it->second;
}

std::string ArgParser::Get(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

int ArgParser::GetInt(const std::string& name, int fallback) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  size_t used = 0;
  int value = 0;
  try {
    value = std::stoi(it->second, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != it->second.size() || it->second.empty()) {
    throw std::invalid_argument("option --" + name + " needs an integer, got '" + it->second + "'");
  }
  return value;
}

void CheckWritable(const std::string& path, const char* what) {
  namespace fs = std::filesystem;
  if (path.empty()) return;
  const fs::path p(path);
  std::error_code error;
  const bool exists = fs::exists(p, error);
  const fs::path target = exists ? p : (p.has_parent_path() ? p.parent_path() : fs::path("."));
  if (!exists && !fs::is_directory(target, error)) {
    throw InputError(path + ": cannot write the " + what + ": the folder " + target.string() +
                     " does not exist");
  }
  if (exists && fs::is_directory(p, error)) {
    throw InputError(path + ": cannot write the " + what + ": it is a folder");
  }
  if (access(target.c_str(), W_OK) != 0) {
    throw InputError(path + ": cannot write the " + what + ": " + std::strerror(errno));
  }
}

}  // namespace pallet::apps
