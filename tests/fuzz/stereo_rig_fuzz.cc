// Rig files (OpenCV FileStorage YAML, XML or JSON) through ParseStereoRig, the text entry point
// of ReadStereoRig. Bad input must come back as InputError; a rig that reads must rectify.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pallet/core/error.h"
#include "pallet/core/stereo_rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const pallet::StereoRig rig = pallet::ParseStereoRig(text, "fuzz_rig.yaml");
    // Read rigs have passed Check(), so their rectification must not throw.
    const pallet::Rectification rectification = rig.ComputeRectification();
    static_cast<void>(rectification);
  } catch (const pallet::InputError&) {
  }
  return 0;
}
