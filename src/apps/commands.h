#pragma once

#include <string>
#include <vector>

// The `pallet` program's subcommands. Each takes the arguments after its name and returns the
// process exit code; it parses arguments, calls the library and prints, nothing more.
namespace pallet::apps {

using Args = std::vector<std::string>;

int RunRender(const Args& args);
int RunRig(const Args& args);
int RunStereo(const Args& args);
int RunCalibrate(const Args& args);
int RunLocate(const Args& args);
int RunEval(const Args& args);
int RunModel(const Args& args);
int RunConfig(const Args& args);
int RunRack(const Args& args);
int RunCheckVolume(const Args& args);

}  // namespace pallet::apps
