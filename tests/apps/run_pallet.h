#pragma once

// Runs the built `pallet` program for the CLI tests and collects its exit code and output.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace pallet::testing {

struct ProgramResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

inline ProgramResult RunPallet(const std::string& arguments) {
  ProgramResult result;
  const std::string command = std::string(PALLET_BINARY_DIR) + "/bin/pallet " + arguments + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

// A file's whole content (empty when it cannot be read).
inline std::string ReadText(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
}

// The numbers of the first array after `"key": [` in a JSON text (enough for the programs'
// flat arrays).
inline std::vector<double> JsonNumbers(const std::string& json, const std::string& key) {
  std::vector<double> numbers;
  const size_t at = json.find("\"" + key + "\": [");
  if (at == std::string::npos) return numbers;
  const size_t begin = json.find('[', at) + 1;
  const size_t end = json.find(']', begin);
  std::stringstream items(json.substr(begin, end - begin));
  for (std::string item; std::getline(items, item, ',');) numbers.push_back(std::stod(item));
  return numbers;
}

// Whether `text` is one JSON object and nothing after it but white space, by its structure:
// brackets balanced outside strings, the object closed at the end (a key written after the
// object's closing brace is not).
inline bool IsOneJsonObject(const std::string& text) {
  size_t i = text.find_first_not_of(" \t\r\n");
  if (i == std::string::npos || text[i] != '{') return false;
  std::vector<char> open;
  bool in_string = false;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      open.push_back(c);
    } else if (c == '}' || c == ']') {
      if (open.empty() || open.back() != (c == '}' ? '{' : '[')) return false;
      open.pop_back();
      if (open.empty()) return text.find_first_not_of(" \t\r\n", i + 1) == std::string::npos;
    }
  }
  return false;
}

// Each line of a JSON Lines text is one object.
inline bool IsJsonLines(const std::string& text) {
  std::stringstream lines(text);
  int n = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (!IsOneJsonObject(line)) return false;
    ++n;
  }
  return n > 0;
}

}  // namespace pallet::testing
