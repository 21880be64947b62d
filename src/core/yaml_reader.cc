#include "yaml_reader.h"

#include <fstream>

namespace pallet::internal {

std::string ReadTextFile(const std::string& path, const std::string& what) {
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
