// pallet config --defaults | --show FILE.yaml [--rack]: the options `pallet locate --config`
// takes, or with --rack those of `pallet rack --config` and `pallet check-volume --config`.
#include <iostream>
#include <string>

#include "args.h"
#include "commands.h"
#include "pallet/locate/config.h"
#include "pallet/rack/config.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet config --defaults [--rack]\n"
    "       pallet config --show FILE.yaml [--rack]\n"
    "  --defaults  prints every option of `pallet locate --config` (the localizer's stages and\n"
    "              the temporal filter) as a configuration file: its default, kind, unit and\n"
    "              meaning; keep the keys you change\n"
    "  --show      reads a configuration file (an unknown key, a bad value or options that do\n"
    "              not hold together are an error naming its line) and prints the options it\n"
    "              changes, then the whole configuration it gives\n"
    "  --rack      the options of `pallet rack --config` and `pallet check-volume --config`\n"
    "              (the volume check's and the beam's) instead\n";

struct ConfigArgs {
  std::string show_path;  // empty: --defaults
  bool rack = false;
};

ConfigArgs ParseArgs(const Args& args) {
  const ArgParser parser(args, {"show"}, {"defaults", "rack"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  if (parser.Has("defaults") == parser.Has("show")) {
    throw UsageError("give one of --defaults and --show FILE");
  }
  return {parser.Get("show", ""), parser.Has("rack")};
}

template <typename Config>
int Show(const std::string& path, const Config& config) {
  const auto changed = ChangedOptions(config);
  std::cout << "# " << path << " changes " << changed.size() << " option"
            << (changed.size() == 1 ? "" : "s") << (changed.empty() ? "" : ":") << "\n";
  for (const OptionInfo& o : changed) {
    std::cout << "#   " << o.name << ": " << o.value << (o.unit.empty() ? "" : " " + o.unit)
              << "\n";
  }
  std::cout << ConfigYaml(config);
  return 0;
}

int Run(const ConfigArgs& args) {
  if (args.show_path.empty()) {
    std::cout << (args.rack ? ConfigYaml(RackConfig()) : ConfigYaml());
    return 0;
  }
  return args.rack ? Show(args.show_path, ReadRackConfig(args.show_path))
                   : Show(args.show_path, ReadLocateConfig(args.show_path));
}

}  // namespace

int RunConfig(const Args& args) {
  return RunSubcommand<ConfigArgs>("config", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
