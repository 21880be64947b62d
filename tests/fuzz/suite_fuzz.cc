// Evaluation suite files (YAML) through ParseSuite: parsed with their scenes (files or written in
// place), never rendered. Paths resolve against the project's scenes/suites/ folder, so scene
// files and bases reach the shipped scenes. Bad input must come back as InputError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pallet/core/error.h"
#include "pallet/eval/evaluation.h"
#include "pallet/eval/suite.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const pallet::Suite suite =
        pallet::ParseSuite(text, "fuzz_suite.yaml", PALLET_SOURCE_DIR "/scenes/suites");
    // The frame list a run would render (placement grids, jitter draws) must come out too.
    static_cast<void>(pallet::CountFrames(suite));
  } catch (const pallet::InputError&) {
  }
  return 0;
}
