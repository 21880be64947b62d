#include "yaml_reader.h"

#include <cstdint>
#include <filesystem>
#include <fstream>

namespace pallet::internal {

// Hand-edited files are small: a larger one is a mistake (an image, a disk image).
constexpr std::uintmax_t kMaxTextFileBytes = 16u << 20;

// Only regular files: a device (/dev/zero) or a pipe named as a base scene would never end.
std::string ReadTextFile(const std::string& path, const std::string& what) {
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(path, error);
  if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status)) {
    throw InputError(path + ": the " + what + " is not a regular file");
  }
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (!error && size > kMaxTextFileBytes) {
    throw InputError(path + ": the " + what + " has " + std::to_string(size) +
                     " bytes; more than " + std::to_string(kMaxTextFileBytes) +
                     " is not a hand-edited file");
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path + ": cannot open the " + what);
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) throw InputError(path + ": cannot read the " + what);
  return text.str();
}

YAML::Node ParseYamlText(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::ostringstream message;
    message << source << ":" << e.mark.line + 1 << ":" << e.mark.column + 1
            << ": not valid YAML: " << e.msg;
    throw InputError(message.str());
  }
}

}  // namespace pallet::internal
