// Scene files (YAML) through ParseScene, parsed only (never rendered). Paths resolve against the
// project's scenes/ folder, so `base:` and `rig:` reach the shipped scenes and calibration
// files, and whatever else a fuzzed path names. Bad input must come back as InputError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pallet/core/error.h"
#include "pallet/synth/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const pallet::Scene scene =
        pallet::ParseScene(text, "fuzz_scene.yaml", PALLET_SOURCE_DIR "/scenes");
    static_cast<void>(scene);
  } catch (const pallet::InputError&) {
  }
  return 0;
}
