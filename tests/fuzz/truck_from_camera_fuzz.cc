// truck_from_camera files (OpenCV FileStorage YAML, XML or JSON) through ParseTruckFromCamera,
// the text entry point of ReadTruckFromCamera; a pose that reads goes into the fork adjustment.
// Bad input must come back as InputError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pallet/core/error.h"
#include "pallet/locate/report.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const pallet::Pose truck_from_camera =
        pallet::ParseTruckFromCamera(text, "fuzz_truck_from_camera.yaml");
    pallet::PalletEstimate pallet;
    pallet.camera_from_pallet.translation() = Eigen::Vector3d(0.0, 0.0, 0.95);
    const pallet::ForkAdjustment adjustment =
        pallet::ComputeForkAdjustment(truck_from_camera, pallet);
    static_cast<void>(adjustment);
  } catch (const pallet::InputError&) {
  }
  return 0;
}
