// The `pallet` program: one binary, one subcommand per job.
#include <iostream>
#include <string>

#include "commands.h"

namespace {

void PrintUsage() {
  std::cout
      << "usage: pallet <command> [options]\n"
         "commands:\n"
         "  locate --rig RIG.yaml (--left L --right R | --sbs FRAME | --sequence PATH |\n"
         "                        --video FILE [--realtime] | --camera N)\n"
         "         [--side short|long] [--expect-mm X,Y,Z] [--truck-from-camera FILE]\n"
         "         [--config FILE.yaml] [--json OUT] [--overlay OUT.png]\n"
         "      find the pallet: pose, pockets, 1-sigma, status (the product's main job)\n"
         "  rack --rig RIG.yaml (--left L --right R | --sbs FRAME) [--expect-mm X,Y,Z]\n"
         "       [--config FILE.yaml] [--json OUT] [--overlay OUT.png]\n"
         "      find the rack's front beam: its top front edge, height, depth, yaw, 1-sigma\n"
         "  check-volume --rig RIG.yaml (--left L --right R | --sbs FRAME) --volume-mm W,H,D\n"
         "               (--above-beam [--expect-mm X,Y,Z] | --center-mm X,Y,Z)\n"
         "               [--config FILE.yaml] [--json OUT] [--overlay OUT.png]\n"
         "      is a box of the slot free: free, occupied (by what) or cannot_tell (why)\n"
         "  render SCENE.yaml (--out DIR | --video DIR) [--seed N] [--frames N]\n"
         "      render a synthetic stereo scene with its ground truth\n"
         "  rig import-zed SN.conf --width W --height H --out RIG.yaml\n"
         "  rig show RIG.yaml\n"
         "      import a ZED factory calibration, or print a rig and its rectification\n"
         "  stereo --rig RIG.yaml (--left L --right R | --sbs FRAME) [--side short|long]\n"
         "         [--expect-mm X,Y,Z] --out DIR\n"
         "      disparity and point cloud of the search window of one stereo frame\n"
         "  calibrate (--left 'L*.png' --right 'R*.png' | --sbs 'F*.png')\n"
         "            --board 9x6 --square-mm 25 --out RIG.yaml\n"
         "            [--report REPORT.json] [--pictures DIR]\n"
         "  calibrate --check RIG.yaml (--left ... --right ... | --sbs ...)\n"
         "            --board 9x6 --square-mm 25\n"
         "      calibrate a stereo rig from chessboard views, or check one\n"
         "  eval SUITE.yaml [SUITE.yaml ...] --out DIR [--jobs N] [--variants LIST]\n"
         "      run evaluation suites on rendered scenes: per-frame results, summary, plots\n"
         "  model --json [--side short|long]\n"
         "      the EPAL model's parts and faces as JSON, for tools outside the product\n"
         "  config (--defaults | --show FILE.yaml) [--rack]\n"
         "      every option `locate --config` (or with --rack, `rack` and `check-volume\n"
         "      --config`) takes, with its default and unit\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    PrintUsage();
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  const pallet::apps::Args args(argv + 2, argv + argc);
  if (command == "render") return pallet::apps::RunRender(args);
  if (command == "rig") return pallet::apps::RunRig(args);
  if (command == "stereo") return pallet::apps::RunStereo(args);
  if (command == "calibrate") return pallet::apps::RunCalibrate(args);
  if (command == "locate") return pallet::apps::RunLocate(args);
  if (command == "eval") return pallet::apps::RunEval(args);
  if (command == "model") return pallet::apps::RunModel(args);
  if (command == "config") return pallet::apps::RunConfig(args);
  if (command == "rack") return pallet::apps::RunRack(args);
  if (command == "check-volume") return pallet::apps::RunCheckVolume(args);
  std::cerr << "pallet: unknown command '" << command << "'\n";
  PrintUsage();
  return 2;
}
