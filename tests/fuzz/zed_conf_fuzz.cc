// ZED factory calibrations (SN<serial>.conf, INI) through ParseZedConf, for each of the ZED's
// resolutions, a ZED width with a wrong height and any size. The last input byte picks the size
// (FuzzedDataProvider takes integers from the end), the rest is the file's text. Bad input must
// come back as InputError; an imported rig must rectify.
#include <cstddef>
#include <cstdint>
#include <string>

#include <fuzzer/FuzzedDataProvider.h>

#include "pallet/calib/zed_conf.h"
#include "pallet/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider input(data, size);
  static const cv::Size kZedSizes[] = {{2208, 1242}, {1920, 1080}, {1280, 720}, {672, 376}};
  const int choice = input.ConsumeIntegralInRange(0, 5);
  cv::Size image_size;
  if (choice < 4) {
    image_size = kZedSizes[choice];
  } else if (choice == 4) {
    image_size =
        cv::Size(kZedSizes[input.ConsumeIntegralInRange(0, 3)].width, input.ConsumeIntegral<int>());
  } else {
    image_size = cv::Size(input.ConsumeIntegral<int>(), input.ConsumeIntegral<int>());
  }
  const std::string text = input.ConsumeRemainingBytesAsString();
  try {
    const pallet::StereoRig rig = pallet::ParseZedConf(text, image_size, "SN_fuzz.conf");
    const pallet::Rectification rectification = rig.ComputeRectification();
    static_cast<void>(rectification);
  } catch (const pallet::InputError&) {
  }
  return 0;
}
