// pallet config --defaults | --show FILE.yaml: the options `pallet locate --config` takes.
#include <iostream>
#include <string>

#include "args.h"
#include "commands.h"
#include "pallet/locate/config.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet config --defaults\n"
    "       pallet config --show FILE.yaml\n"
    "  --defaults  prints every option of `pallet locate --config` (the localizer's stages and\n"
    "              the temporal filter) as a configuration file: its default, kind, unit and\n"
    "              meaning; keep the keys you change\n"
    "  --show      reads a configuration file (an unknown key, a bad value or options that do\n"
    "              not hold together are an error naming its line) and prints the options it\n"
    "              changes, then the whole configuration it gives\n";

struct ConfigArgs {
  std::string show_path;  // empty: --defaults
};

ConfigArgs ParseArgs(const Args& args) {
  const ArgParser parser(args, {"show"}, {"defaults"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  if (parser.Has("defaults") == parser.Has("show")) {
    throw UsageError("give one of --defaults and --show FILE");
  }
  return {parser.Get("show", "")};
}

int Run(const ConfigArgs& args) {
  if (args.show_path.empty()) {
    std::cout << ConfigYaml();
    return 0;
  }
  const LocateConfig config = ReadLocateConfig(args.show_path);
  const auto changed = ChangedOptions(config);
  std::cout << "# " << args.show_path << " changes " << changed.size() << " option"
            << (changed.size() == 1 ? "" : "s") << (changed.empty() ? "" : ":") << "\n";
  for (const OptionInfo& o : changed) {
    std::cout << "#   " << o.name << ": " << o.value << (o.unit.empty() ? "" : " " + o.unit)
              << "\n";
  }
  std::cout << ConfigYaml(config);
  return 0;
}

}  // namespace

int RunConfig(const Args& args) {
  return RunSubcommand<ConfigArgs>("config", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
