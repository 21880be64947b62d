#pragma once

#include <iostream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace pallet::apps {

// A usage error: the message goes out with the usage text and exit code 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A small parser for `--name value`, `--flag` and positional arguments. Unknown options and
// missing values are errors (std::invalid_argument with a sentence for the user).
class ArgParser {
 public:
  // `value_options` take a value, `flag_options` do not; both without the leading "--".
  ArgParser(const std::vector<std::string>& args, const std::vector<std::string>& value_options,
            const std::vector<std::string>& flag_options = {});

  bool Has(const std::string& name) const { return values_.count(name) > 0; }
  std::string Get(const std::string& name) const;  // throws if absent
  std::string Get(const std::string& name, const std::string& fallback) const;
  int GetInt(const std::string& name, int fallback) const;
  const std::vector<std::string>& Positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

// An output that cannot be written is found before the work starts (InputError naming `what`
// and the reason): the file, or where it does not exist yet, its folder, must be writable.
void CheckWritable(const std::string& path, const char* what);

// The frame of a subcommand: `--help` prints the usage (exit 0); a std::invalid_argument from
// `parse` is a usage error (the message and the usage on stderr, exit 2); any exception from
// `run` is printed as it is (exit 1). Otherwise `run`'s exit code.
template <typename Parsed, typename Parse, typename Run>
int RunSubcommand(const char* name, const char* usage, const std::vector<std::string>& args,
                  Parse parse, Run run) {
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    std::cout << usage;
    return 0;
  }
  Parsed parsed;
  try {
    parsed = parse(args);
  } catch (const std::invalid_argument& e) {
    std::cerr << "pallet " << name << ": " << e.what() << "\n" << usage;
    return 2;
  }
  try {
    return run(parsed);
  } catch (const std::exception& e) {
    std::cerr << "pallet " << name << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace pallet::apps
